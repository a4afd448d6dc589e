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
# The exported URDF's own forward kinematics (composed in Python from its joint origins and axes)
# against `kr210ctl fk` on random joints (tests/cli/urdf_fk_test.py).
add_test(NAME UrdfExport.ForwardKinematicsMatchesModel
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/urdf_fk_test.py $<TARGET_FILE:kr210ctl> 100)
set_tests_properties(UrdfExport.ForwardKinematicsMatchesModel PROPERTIES LABELS unit TIMEOUT 120)
