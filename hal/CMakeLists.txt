kr210_add_module(NAME hal PUBLIC_DEPS Eigen3::Eigen)
