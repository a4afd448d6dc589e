# Every tests/kinematics/*_test.cpp is part of the one test executable of this module.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME kinematics_tests SOURCES ${sources} LIBS kr210::kinematics kr210::config kr210::test_support Threads::Threads)
endif()
# trig_test.cpp reaches into the module's private trig.hpp.
if(TARGET kinematics_tests)
  target_include_directories(kinematics_tests PRIVATE ${PROJECT_SOURCE_DIR}/kinematics/src)
endif()
