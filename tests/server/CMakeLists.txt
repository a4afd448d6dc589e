# Every tests/server/*_test.cpp is part of the one test executable of this module. The ServeSim
# and ServeVcan suites start the real kr210ctl serve (and kr210-drives) and drive it only through
# its HTTP API; the rest are unit tests of the request side.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources AND TARGET kr210::server)
  kr210_add_test(NAME server_tests SOURCES ${sources} LIBS kr210::server kr210::config yaml-cpp
                 Threads::Threads)
  target_compile_definitions(server_tests PRIVATE KR210_CTL_EXE="$<TARGET_FILE:kr210ctl>")
  if(TARGET kr210-drives)
    target_compile_definitions(server_tests PRIVATE KR210_DRIVES_EXE="$<TARGET_FILE:kr210-drives>")
    add_dependencies(server_tests kr210-drives kr210ctl)
  else()
    target_compile_definitions(server_tests PRIVATE KR210_DRIVES_EXE="")
    add_dependencies(server_tests kr210ctl)
  endif()
endif()
