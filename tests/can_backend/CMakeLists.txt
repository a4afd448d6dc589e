# Every tests/can_backend/*_test.cpp is part of the one test executable of this module.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME can_backend_tests SOURCES ${sources} LIBS kr210::can_backend kr210::control kr210::config kr210::test_support kr210::test_process Threads::Threads nlohmann_json::nlohmann_json)
endif()
# The end-to-end fail-safe tests (failsafe_vcan_test.cpp) start the real executables.
if(TARGET can_backend_tests)
  target_compile_definitions(can_backend_tests PRIVATE KR210_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                       KR210_CTL_EXE="$<TARGET_FILE:kr210ctl>")
  if(TARGET kr210-drives)
    target_compile_definitions(can_backend_tests PRIVATE KR210_DRIVES_EXE="$<TARGET_FILE:kr210-drives>")
    add_dependencies(can_backend_tests kr210-drives kr210ctl)
  else()
    target_compile_definitions(can_backend_tests PRIVATE KR210_DRIVES_EXE="")
    add_dependencies(can_backend_tests kr210ctl)
  endif()
endif()
