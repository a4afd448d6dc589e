# Every tests/motion/*_test.cpp is part of the one test executable of this module.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME motion_tests SOURCES ${sources} LIBS kr210::motion kr210::test_support)
endif()
