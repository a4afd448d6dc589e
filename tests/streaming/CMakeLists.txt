# Every tests/streaming/*_test.cpp is part of the one test executable of this module.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME streaming_tests SOURCES ${sources} LIBS kr210::streaming kr210::config kr210::test_support Threads::Threads)
endif()
