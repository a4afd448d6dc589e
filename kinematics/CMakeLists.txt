kr210_add_module(NAME kinematics PUBLIC_DEPS Eigen3::Eigen)
