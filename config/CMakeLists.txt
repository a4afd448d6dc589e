kr210_add_module(NAME config PUBLIC_DEPS kr210::kinematics Eigen3::Eigen yaml-cpp)
target_compile_definitions(kr210_config PUBLIC KR210_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
