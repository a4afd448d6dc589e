#pragma once
/// The robot as data: modified-DH table, tool frame, DH-to-URDF gripper rotation and joint limits.
/// Immutable after set-up; hot functions take `const RobotModel&`.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <optional>

namespace kr210::kinematics {

inline constexpr int kNumJoints = 6;
inline constexpr double kPi = 3.14159265358979323846;

/// Degrees to radians as deg / 180 * pi, so that 90 and 180 degrees give exactly pi/2 and pi.
[[nodiscard]] constexpr double deg_to_rad(double deg) noexcept {
  return deg / 180.0 * kPi;
}
[[nodiscard]] constexpr double rad_to_deg(double rad) noexcept {
  return rad / kPi * 180.0;
}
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
  /// Elbow within this angle [rad] of fully stretched or fully folded is the elbow singularity
  /// (the boundary of the workspace).
  double elbow_singularity_rad = 1e-3;
};

/// The arm in the ortho-parallel (OPW) parametrisation (Brandstoetter et al. 2014), derived from
/// the DH table: a1, a2 (= -DH a3), b (lateral offset), c1 (= d1), c2 (= DH a2), c3 (= d4),
/// c4 (= tool d) [m] and the joint offsets [rad]: q = q_opw + offsets_rad, i.e. the offsets are the
/// joint positions of the OPW zero pose (upper arm and forearm straight up).
struct OpwParameters {
  double a1_m = 0.0;
  double a2_m = 0.0;
  double b_m = 0.0;
  double c1_m = 0.0;
  double c2_m = 0.0;
  double c3_m = 0.0;
  double c4_m = 0.0;
  JointVector offsets_rad = JointVector::Zero();
};

/// The OPW parameters of `model`, or nothing when the DH table is not an ortho-parallel arm with
/// a spherical wrist of the KR210's axis layout (alpha = 0, -pi/2, 0, -pi/2, pi/2, -pi/2; a0 = a4
/// = a5 = 0; d5 = d6 = 0; tool row alpha = a = 0). The closed-form IK needs this structure.
/// noexcept, no allocation.
[[nodiscard]] std::optional<OpwParameters> opw_parameters(const RobotModel& model) noexcept;

/// The KR210 defaults (Udacity kr210.urdf.xacro geometry); tests check them against
/// config/kr210.yaml.
RobotModel kr210_defaults();

}  // namespace kr210::kinematics
