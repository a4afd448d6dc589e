# Tests of `kr210ctl plot` and `kr210ctl view` on the data they write, plus the synthetic
# telemetry generator they (and tools/browser-test) use until and besides real runs.
add_library(kr210_synthetic_telemetry STATIC synthetic_telemetry.cpp)
target_include_directories(kr210_synthetic_telemetry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kr210_synthetic_telemetry PUBLIC kr210::config kr210::kinematics kr210::control
                                                PRIVATE kr210_warnings kr210_sanitizers)

kr210_test_debug_info(kr210_synthetic_telemetry)

# The command-line front end is for tools/browser-test, which uses the default build; the
# sanitizer build leaves it out (its code is the library above, which plot_tests cover).
if(NOT KR210_SANITIZE)
  add_executable(kr210_synth_telemetry synth_telemetry_main.cpp)
  target_link_libraries(kr210_synth_telemetry PRIVATE kr210_synthetic_telemetry CLI11::CLI11
                                                      kr210_warnings)
  kr210_test_debug_info(kr210_synth_telemetry)
endif()

# Every tests/plot/*_test.cpp is part of the one test executable. The tests run kr210ctl itself.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME plot_tests SOURCES ${sources}
                 LIBS kr210_synthetic_telemetry kr210::config kr210::kinematics Threads::Threads
                      nlohmann_json::nlohmann_json)
  target_include_directories(plot_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools/plot)
  add_dependencies(plot_tests kr210ctl)
endif()
