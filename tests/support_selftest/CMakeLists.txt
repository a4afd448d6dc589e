kr210_add_test(NAME support_tests SOURCES alloc_guard_test.cpp LIBS kr210::test_support)
