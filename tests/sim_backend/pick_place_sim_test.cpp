// The pick-and-place job end to end against the ODE world (label sim).
#include "kr210/control/pick_place.hpp"
#include "kr210/sim_backend/sim.hpp"

#include "kr210/config/controller.hpp"
#include "kr210/config/scene.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace {

kr210::config::RobotConfig robot_config() {
  return kr210::config::load_robot(kr210::config::default_robot_path());
}

kr210::config::ControllerConfig stepped_config() {
  kr210::config::ControllerConfig config;
  config.telemetry.enabled = false;
  config.realtime.lock_memory = false;
  config.realtime.fifo_priority = 0;
  return config;
}

kr210::control::PickPlaceResult pick(const Eigen::Vector3d& target, double speed = 1.0) {
  const auto scene = kr210::config::load_scene(kr210::config::default_scene_path());
  const auto robot = robot_config();
  kr210::sim::SimOptions options;
  options.object_position_m = target;
  kr210::sim::SimBackend sim(robot, scene, options);
  kr210::control::PickPlaceOptions run;
  run.speed_fraction = speed;
  run.progress = [](const std::string& line) { std::printf("%s\n", line.c_str()); };
  return kr210::control::run_pick_place(robot, stepped_config(), scene, sim, target, run);
}

TEST(PickPlaceSim, AllNineSpawnLocations) {
  const auto scene = kr210::config::load_scene(kr210::config::default_scene_path());
  for (const auto& target : scene.target.spawn_locations_m) {
    const auto result = pick(target);
    EXPECT_TRUE(result.placed) << result.reason;
    std::printf("cycle %.2f err %.4f\n", result.cycle_time_s, result.max_following_error_rad);
  }
}

}  // namespace
