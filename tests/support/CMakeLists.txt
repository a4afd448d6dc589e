# kr210::test_support: helpers shared by the test executables (allocation counting guard).
add_library(kr210_test_support STATIC alloc_guard.cpp)
target_include_directories(kr210_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kr210_test_support PRIVATE kr210_warnings kr210_sanitizers)
add_library(kr210::test_support ALIAS kr210_test_support)

# kr210::test_process: a program started as a child process (the vcan and serve tests). Its own
# library: linking test_support would also replace operator new/delete.
add_library(kr210_test_process STATIC child_process.cpp)
target_include_directories(kr210_test_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kr210_test_process PRIVATE kr210_warnings kr210_sanitizers)
add_library(kr210::test_process ALIAS kr210_test_process)
