# kr210::test_support: helpers shared by the test executables (allocation counting guard).
add_library(kr210_test_support STATIC alloc_guard.cpp)
target_include_directories(kr210_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kr210_test_support PRIVATE kr210_warnings kr210_sanitizers)
add_library(kr210::test_support ALIAS kr210_test_support)
