# Every tests/server/*_test.cpp is part of the one test executable of this module. The ServeSim
# and ServeVcan suites start the real kr210ctl serve (and kr210-drives) and drive it only through
# its HTTP API; the rest are unit tests of the request side.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources AND TARGET kr210::server)
  kr210_add_test(NAME server_tests SOURCES ${sources} LIBS kr210::server kr210::config yaml-cpp kr210::test_support
                 kr210::test_process Threads::Threads)
  target_compile_definitions(server_tests PRIVATE KR210_CTL_EXE="$<TARGET_FILE:kr210ctl>")
  if(TARGET kr210-drives)
    target_compile_definitions(server_tests PRIVATE KR210_DRIVES_EXE="$<TARGET_FILE:kr210-drives>")
    add_dependencies(server_tests kr210-drives kr210ctl)
  else()
    target_compile_definitions(server_tests PRIVATE KR210_DRIVES_EXE="")
    add_dependencies(server_tests kr210ctl)
  endif()
endif()

# The Python client and the vision example (tools/python) against the real serve: Debian's
# python3 with python3-websockets (a python3 earlier on PATH, e.g. pyenv's, may lack it).
find_program(KR210_PYTHON3 NAMES python3 HINTS /usr/bin)
if(KR210_PYTHON3 AND TARGET kr210ctl)
  execute_process(COMMAND ${KR210_PYTHON3} -c "import websockets" RESULT_VARIABLE ws_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(ws_missing)
    message(STATUS "ServeSim.PythonClientAndVisionExample left out: ${KR210_PYTHON3} has no websockets (python3-websockets)")
  else()
    add_test(NAME ServeSim.PythonClientAndVisionExample
             COMMAND ${KR210_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python/client_test.py)
    set_tests_properties(ServeSim.PythonClientAndVisionExample PROPERTIES LABELS sim TIMEOUT 600
                         ENVIRONMENT "KR210_CTL_EXE=$<TARGET_FILE:kr210ctl>;KR210_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  endif()
endif()
