kr210_add_module(NAME control PUBLIC_DEPS kr210::kinematics kr210::motion kr210::hal kr210::config kr210::planning kr210::collision spdlog::spdlog Threads::Threads)
