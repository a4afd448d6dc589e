# Tests of the scripts in tools/ (shell, no GoogleTest): label unit.
add_test(NAME ScriptsHelp.EveryScriptAnswersHelp
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts_help_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(ScriptsHelp.EveryScriptAnswersHelp PROPERTIES LABELS unit TIMEOUT 120)
add_test(NAME ViewerLock.EveryPackageRunsOnDebianNode18
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer_lock_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(ViewerLock.EveryPackageRunsOnDebianNode18 PROPERTIES LABELS unit TIMEOUT 60)
# The README's readme-check command lines name scripts that exist and kr210ctl options that
# `--help` lists (quick; tools/test also runs them all, in order: tests/tools/readme_test.py).
add_test(NAME ReadmeCommands.NameExistingScriptsAndOptions
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/readme_test.py ${PROJECT_SOURCE_DIR}
                 --flags ${PROJECT_BINARY_DIR})
set_tests_properties(ReadmeCommands.NameExistingScriptsAndOptions PROPERTIES LABELS unit TIMEOUT 60)
