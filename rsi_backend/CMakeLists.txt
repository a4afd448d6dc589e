kr210_add_module(NAME rsi_backend PUBLIC_DEPS kr210::hal kr210::config PRIVATE_DEPS Threads::Threads)
