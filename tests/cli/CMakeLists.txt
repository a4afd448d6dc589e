# End-to-end tests of the kr210ctl command line: arguments, exit statuses and --json contracts.
# The tests parse every --json output with nlohmann-json, as a script would.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  # drives_text.cpp: the drives actions' text printer is a pure function of their JSON result,
  # tested on fixtures here (the bus itself: the vcan tests).
  kr210_add_test(NAME cli_tests SOURCES ${sources}
                 ${PROJECT_SOURCE_DIR}/tools/kr210ctl/drives_text.cpp LIBS kr210::kinematics
                 nlohmann_json::nlohmann_json)
  target_include_directories(cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools/kr210ctl)
  target_compile_definitions(cli_tests PRIVATE KR210_VERSION="${PROJECT_VERSION}")
  add_dependencies(cli_tests kr210ctl)
endif()
