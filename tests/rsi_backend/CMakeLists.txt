# Every tests/rsi_backend/*_test.cpp is part of the one test executable of this module. The loop
# tests run the emulated KRC (kr210::rsi::run_krc) and the controller on 127.0.0.1 only.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME rsi_backend_tests SOURCES ${sources} LIBS kr210::rsi_backend kr210::control kr210::config kr210::kinematics kr210::test_support Threads::Threads)
endif()
