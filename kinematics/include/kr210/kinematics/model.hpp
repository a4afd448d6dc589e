#pragma once
/// The robot as data: modified-DH table, tool frame, DH-to-URDF gripper rotation and joint limits.
/// Immutable after set-up; hot functions take `const RobotModel&`.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>

namespace kr210::kinematics {

inline constexpr int kNumJoints = 6;
using JointVector = Eigen::Matrix<double, kNumJoints, 1>;
using Pose = Eigen::Isometry3d;

/// One row of a modified (Craig) DH table: T(i-1 -> i) = Rx(alpha) * Tx(a) * Rz(theta) * Tz(d),
/// with theta = q_i + theta_offset_rad for a revolute joint (the tool row has q = 0).
struct DhRow {
  double alpha_rad = 0.0;
  double a_m = 0.0;
  double d_m = 0.0;
  double theta_offset_rad = 0.0;
};

/// Per-joint limits. Position [rad], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3].
struct JointLimits {
  JointVector lower_rad = JointVector::Zero();
  JointVector upper_rad = JointVector::Zero();
  JointVector velocity_rad_s = JointVector::Zero();
  JointVector acceleration_rad_s2 = JointVector::Zero();
  JointVector jerk_rad_s3 = JointVector::Zero();
};

struct RobotModel {
  std::array<DhRow, kNumJoints> joints{};  ///< rows 0-1 .. 5-6
  DhRow tool{};                            ///< row 6-gripper (fixed)
  /// R_urdf(gripper_link) = R_dh(gripper) * dh_to_urdf (KR210: Rz(pi) * Ry(-pi/2)).
  Eigen::Matrix3d dh_to_urdf = Eigen::Matrix3d::Identity();
  JointLimits limits{};
  /// Weights of the joint distance used to pick the IK solution nearest a seed.
  JointVector selection_weights = JointVector::Ones();
  /// |q5| below this [rad] is the wrist singularity.
  double wrist_singularity_rad = 1e-3;
  /// Wrist centre closer than this to the base axis [m] is the shoulder singularity.
  double shoulder_singularity_m = 1e-3;
};

/// The KR210 defaults (Udacity kr210.urdf.xacro geometry); tests check them against
/// config/kr210.yaml.
RobotModel kr210_defaults();

}  // namespace kr210::kinematics
