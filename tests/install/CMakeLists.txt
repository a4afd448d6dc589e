# The outside-project test (CTest label `install`): installs this build tree into a scratch prefix
# and builds the README's "Use it as a library" example against it with find_package.
add_test(NAME Install.OutsideProjectBuildsAgainstTheInstalledTree
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/outside
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/outside_project.cmake)
set_tests_properties(Install.OutsideProjectBuildsAgainstTheInstalledTree
                     PROPERTIES LABELS install TIMEOUT 1200)
