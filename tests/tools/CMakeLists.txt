# Tests of the scripts in tools/ (shell, no GoogleTest): label unit.
add_test(NAME ScriptsHelp.EveryScriptAnswersHelp
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts_help_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(ScriptsHelp.EveryScriptAnswersHelp PROPERTIES LABELS unit TIMEOUT 120)
add_test(NAME ViewerLock.EveryPackageRunsOnDebianNode18
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer_lock_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(ViewerLock.EveryPackageRunsOnDebianNode18 PROPERTIES LABELS unit TIMEOUT 60)
