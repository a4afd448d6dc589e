kr210_add_module(NAME can_backend PUBLIC_DEPS kr210::hal kr210::config)
