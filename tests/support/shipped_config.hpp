#pragma once
// The shipped configuration files (config/), loaded once per test executable. Header-only: a
// test that includes it links kr210::config.
#include "kr210/config/controller.hpp"
#include "kr210/config/paths.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"

namespace kr210::testing::shipped {

inline const config::RobotConfig& robot() {
  static const auto config = config::load_robot(config::default_robot_path());
  return config;
}

inline const config::SceneConfig& scene() {
  static const auto config = config::load_scene(config::default_scene_path());
  return config;
}

/// The shipped controller.yaml with telemetry off (a test writes no CSV unless it asks to).
inline config::ControllerConfig controller_config() {
  auto config = config::load_controller(config::default_controller_path());
  config.telemetry.enabled = false;
  return config;
}

}  // namespace kr210::testing::shipped
