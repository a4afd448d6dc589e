kr210_add_module(NAME kinematics PUBLIC_DEPS Eigen3::Eigen)
# The sanitizer build leaves the AVX2 copies out, so that CI tests the portable code as well (the
# default build runs the AVX2 copy on machines that have it).
if(NOT KR210_TARGET_CLONES)
  target_compile_definitions(kr210_kinematics PRIVATE KR210_NO_TARGET_CLONES)
endif()
