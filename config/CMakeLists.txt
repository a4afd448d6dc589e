kr210_add_module(NAME config PUBLIC_DEPS kr210::kinematics Eigen3::Eigen yaml-cpp)
# The default configuration files are found at run time (default_config_dir(), paths.hpp), never
# by a path compiled in; BUILD/share/kr210/config links to this folder (cmake/install.cmake).
