#pragma once
// Shared by the tests of tests/kinematics: random configurations and pose errors.
#include "kr210/kinematics/kinematics.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <random>

namespace kr210::kinematics::test {

/// Uniform random joint vector within the model's position limits.
inline JointVector random_in_limits(const RobotModel& model, std::mt19937_64& rng) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) {
    std::uniform_real_distribution<double> dist(model.limits.lower_rad[i],
                                                model.limits.upper_rad[i]);
    q[i] = dist(rng);
  }
  return q;
}

/// Angle [rad] of the rotation between two rotations, accurate for tiny angles
/// (|R1 - R2|_F = 2 sqrt(2) sin(angle / 2); acos of the trace would lose half the digits).
inline double rotation_error(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double chord = (a - b).norm() / (2.0 * std::sqrt(2.0));
  return 2.0 * std::asin(std::min(chord, 1.0));
}

}  // namespace kr210::kinematics::test
