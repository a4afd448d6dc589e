kr210_add_module(NAME collision PUBLIC_DEPS kr210::config PRIVATE_DEPS fcl)
