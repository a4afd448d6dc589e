# Trajectories (PTP, stop, LIN, sequences, sampling): kinematics and Eigen only, so a project that
# plans motion links neither the controller nor yaml-cpp and spdlog.
kr210_add_module(NAME motion PUBLIC_DEPS kr210::kinematics)
