# Every tests/rsi_backend/*_test.cpp is part of the one test executable of this module. The loop
# tests run the emulated KRC (kr210::rsi::run_krc) and the controller on 127.0.0.1 only.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME rsi_backend_tests SOURCES ${sources} LIBS kr210::rsi_backend kr210::control kr210::config kr210::kinematics kr210::test_support Threads::Threads)
endif()
if(TARGET rsi_backend_tests)
  # RsiCli runs kr210ctl and kr210-krc as processes; the JSON is parsed as a script would.
  target_link_libraries(rsi_backend_tests PRIVATE nlohmann_json::nlohmann_json kr210::test_process)
  if(TARGET kr210-krc)
    add_dependencies(rsi_backend_tests kr210ctl kr210-krc)
    target_compile_definitions(rsi_backend_tests PRIVATE KR210_HAVE_KRC_TOOL=1)
  endif()
endif()
