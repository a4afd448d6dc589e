# Every tests/collision/*_test.cpp is part of the one test executable of this module.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME collision_tests SOURCES ${sources} LIBS kr210::collision kr210::control kr210::config kr210::kinematics kr210::test_support Threads::Threads)
endif()
