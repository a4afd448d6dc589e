kr210_add_module(NAME sim_backend PUBLIC_DEPS kr210::hal kr210::config PRIVATE_DEPS PkgConfig::ODE)
