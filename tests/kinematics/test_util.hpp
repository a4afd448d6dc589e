#pragma once
// Shared helpers of the kinematics tests: seeded random configurations and pose errors.

#include "kr210/kinematics/kinematics.hpp"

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

inline double position_error(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm();
}

/// Pose from a position and a quaternion given as x, y, z, w.
inline Pose pose_from(const Eigen::Vector3d& position, double qx, double qy, double qz, double qw) {
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  pose.translation() = position;
  return pose;
}

}  // namespace kr210::kinematics::test
