kr210_add_module(NAME hal PUBLIC_DEPS Eigen3::Eigen)
# Backends log their lifecycle transitions (configure/activate/deactivate, never read/write) the
# way ros2_control hardware components do; spdlog is public so modules above the HAL (the
# control loop's set-up code) log through the same library.
target_link_libraries(kr210_hal PUBLIC spdlog::spdlog)
