#pragma once
/// A synthetic but realistic telemetry file for testing the plots and the replay before (and
/// besides) real runs: one pick-and-place of a shelf target into the bin, as smooth joint-space
/// moves (quintic blends) between IK solutions of the task poses of the scene config, with a
/// lagging "measured" arm, a gripper that closes on the cylinder, and the cylinder's pose from the
/// robot's forward kinematics while it is held. Seeded: the same options give the same file.
/// Test code: allocates and throws.

#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace kr210::testing {

struct SyntheticOptions {
  int target = 2;               ///< 1-based spawn location of the scene
  double period_s = 0.001;      ///< control period
  double speed_fraction = 0.8;  ///< peak joint speed as a fraction of its limit
  /// Multiplies every joint speed after the durations are chosen: > 1 breaks the limits on
  /// purpose (for tests that must see a violation).
  double overspeed = 1.0;
  double lag_s = 0.006;  ///< the measured arm trails the command by about this
  std::uint32_t seed = 7;
};

/// The gripper pose at one sample time, from the kinematics module's forward().
struct ExpectedSample {
  double t_s = 0.0;
  std::array<double, 6> q{};
  Eigen::Vector3d gripper_m = Eigen::Vector3d::Zero();  ///< gripper_link origin in base_link
};

struct SyntheticRun {
  std::string csv;  ///< the telemetry file's text
  std::size_t rows = 0;
  std::vector<ExpectedSample> samples;  ///< a few samples, one per phase, for cross-checks
  Eigen::Vector3d final_object_m = Eigen::Vector3d::Zero();
  double duration_s = 0.0;
};

/// Generates the run; throws std::runtime_error if a task pose has no IK solution within limits.
SyntheticRun make_synthetic_run(const config::RobotConfig& robot, const config::SceneConfig& scene,
                                const SyntheticOptions& options);

/// The samples and facts of a run as JSON, for the browser test.
std::string expected_json(const SyntheticRun& run, const config::SceneConfig& scene);

}  // namespace kr210::testing
