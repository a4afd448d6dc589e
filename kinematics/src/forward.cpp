// Forward kinematics, Jacobian and rotation helpers of the KR210 (modified DH, URDF output).
#include "kr210/kinematics/kinematics.hpp"
#include "trig.hpp"

#include <cmath>

namespace kr210::kinematics {

using detail::sincos_exact;

Pose dh_transform(const DhRow& row, double q_rad) noexcept {
  detail::Frame t;
  detail::apply_dh(t, row, q_rad);
  Pose out;
  detail::store(t, out);
  return out;
}

// Flattened: GCC at -O2 kept the small helpers out of line (calls, spills).
KR210_KINEMATICS_HOT Pose forward(const RobotModel& model, const JointVector& q) noexcept {
  detail::SinCos theta[kNumJoints];
  detail::sincos_joints(model.joints, q, theta);
  detail::Frame t;
  detail::chain(t, model.joints, theta, [](int, const detail::Frame&) {});
  detail::apply_dh(t, model.tool, 0.0);
  Pose out;
  detail::store(t, out, &model.dh_to_urdf);
  return out;
}

KR210_KINEMATICS_HOT void forward_all(const RobotModel& model, const JointVector& q,
                                      LinkFrames& out) noexcept {
  detail::SinCos theta[kNumJoints];
  detail::sincos_joints(model.joints, q, theta);
  detail::Frame t;
  detail::chain(t, model.joints, theta, [&out](int i, const detail::Frame& frame) {
    detail::store(frame, out.frames[static_cast<std::size_t>(i)]);
  });
  detail::apply_dh(t, model.tool, 0.0);
  detail::store(t, out.frames[kNumJoints], &model.dh_to_urdf);
}

Jacobian jacobian(const RobotModel& model, const JointVector& q) noexcept {
  LinkFrames frames;
  forward_all(model, q, frames);
  const Eigen::Vector3d tip = frames.frames[kNumJoints].translation();
  Jacobian j;
  for (int i = 0; i < kNumJoints; ++i) {
    // Modified DH: joint i turns about z of frame i, through the origin of frame i.
    const Pose& frame = frames.frames[static_cast<std::size_t>(i)];
    const Eigen::Vector3d axis = frame.linear().col(2);
    j.block<3, 1>(0, i) = axis.cross(tip - frame.translation());
    j.block<3, 1>(3, i) = axis;
  }
  return j;
}

double manipulability(const RobotModel& model, const JointVector& q) noexcept {
  // For a square Jacobian sqrt(det(J J^T)) = |det J|, which avoids the product and the root.
  return std::abs(jacobian(model, q).determinant());
}

Eigen::Matrix3d rotation_from_rpy(double roll_rad, double pitch_rad, double yaw_rad) noexcept {
  const auto [sr, cr] = sincos_exact(roll_rad);
  const auto [sp, cp] = sincos_exact(pitch_rad);
  const auto [sy, cy] = sincos_exact(yaw_rad);
  Eigen::Matrix3d r;
  // clang-format off
  r << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
       sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
       -sp,     cp * sr,                cp * cr;
  // clang-format on
  return r;
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& r) noexcept {
  const double cos_pitch = std::hypot(r(0, 0), r(1, 0));
  const double pitch = std::atan2(-r(2, 0), cos_pitch);
  // Below this cos(pitch) roll and yaw are one rotation about z; give it all to yaw.
  constexpr double kGimbalLock = 1e-12;
  if (cos_pitch < kGimbalLock) {
    return {0.0, pitch, std::atan2(-r(0, 1), r(1, 1))};
  }
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

}  // namespace kr210::kinematics
