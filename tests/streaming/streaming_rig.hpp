#pragma once
// Shared by the tests of tests/streaming: the start pose and the robot they run the loop with.
#include "kr210/config/robot.hpp"
#include "kr210/kinematics/kinematics.hpp"

namespace kr210::streaming::test {

/// A start away from the wrist singularity (q5 = 0.5), so Cartesian targets have one IK answer.
inline kinematics::JointVector home() {
  kinematics::JointVector q;
  q << 0.0, 0.2, -0.2, 0.0, 0.5, 0.0;
  return q;
}

/// The KR210 with the built-in model (no config file needed).
inline config::RobotConfig kr210() {
  config::RobotConfig r;
  r.model = kinematics::kr210_defaults();
  return r;
}

}  // namespace kr210::streaming::test
