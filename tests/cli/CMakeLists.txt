# End-to-end tests of the kr210ctl command line: arguments, exit statuses and --json contracts.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME cli_tests SOURCES ${sources} LIBS kr210::kinematics)
  add_dependencies(cli_tests kr210ctl)
endif()
