# Every tests/motion/*_test.cpp is part of the one test executable of this module.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME motion_tests SOURCES ${sources} LIBS kr210::motion kr210::test_support)
  # One file per unit for now: its files share names (kCaseDivisor with a value per file).
  set_target_properties(motion_tests PROPERTIES UNITY_BUILD OFF)
endif()
