kr210_add_module(NAME control PUBLIC_DEPS kr210::kinematics kr210::hal kr210::config kr210::planning spdlog::spdlog Threads::Threads)
