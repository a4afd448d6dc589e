kr210_add_module(NAME kinematics PUBLIC_DEPS Eigen3::Eigen)
# The sanitizer build leaves the AVX2 copies out, so that CI tests the portable code as well (the
# default build runs the AVX2 copy on machines that have it).
if(NOT KR210_TARGET_CLONES)
  target_compile_definitions(kr210_kinematics PRIVATE KR210_NO_TARGET_CLONES)
endif()
# trig.hpp's 4-lane vectors are returned by value from always-inline helpers only; GCC's note
# that such a return has a different ABI without AVX concerns calls that never exist here.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(kr210_kinematics PRIVATE -Wno-psabi)
endif()
