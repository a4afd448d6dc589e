kr210_add_module(NAME streaming PUBLIC_DEPS kr210::control kr210::kinematics kr210::motion Threads::Threads)
