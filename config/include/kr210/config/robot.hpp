#pragma once
/// The robot configuration (config/kr210.yaml): kinematic model, limits, and the physical facts
/// the simulator needs (link masses and inertias, URDF joint origins and axes, gripper).
/// Loading is set-up code: it allocates and throws ConfigError.

#include "kr210/config/collision_model.hpp"
#include "kr210/kinematics/model.hpp"

#include <Eigen/Core>

#include <array>
#include <string>

namespace kr210::config {

/// One rigid link as in the robot description (URDF <inertial>).
struct LinkInertia {
  std::string name;
  double mass_kg = 0.0;
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();  ///< centre of mass in the link frame
  Eigen::Vector3d inertia_diag_kg_m2 = Eigen::Vector3d::Zero();  ///< ixx, iyy, izz (products 0)
};

/// One URDF joint: origin of the child frame in the parent frame (rpy = 0 for the KR210), axis.
struct UrdfJoint {
  std::string name;
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double effort_limit = 0.0;  ///< [N m] for revolute joints, [N] for prismatic
};

struct GripperConfig {
  /// Finger joint travel [m]; positive closes. Inner gap = closed_gap_offset_m - 2 q.
  double finger_lower_m = -0.01;
  double finger_upper_m = 0.06;
  double finger_velocity_m_s = 0.05;
  double finger_effort_n = 100.0;
  double finger_damping = 0.7;
  double gap_at_zero_m = 0.12;    ///< inner-face gap at q = 0
  double open_command_m = -0.01;  ///< finger q commanded by "open"
  double close_command_m = 0.02;  ///< finger q commanded by "close"
  double friction_mu = 30.0;
  /// gripper_base box and finger box sizes [m] (x, y, z) and the finger joint origins.
  Eigen::Vector3d base_box_m = Eigen::Vector3d(0.15, 0.20, 0.10);
  Eigen::Vector3d finger_box_m = Eigen::Vector3d(0.15, 0.025, 0.05);
  Eigen::Vector3d right_finger_origin_m = Eigen::Vector3d(0.15, -0.0725, 0.0);
  Eigen::Vector3d left_finger_origin_m = Eigen::Vector3d(0.15, 0.0725, 0.0);
  double finger_mass_kg = 0.1;
};

struct RobotConfig {
  kinematics::RobotModel model;
  /// base_link, link_1..link_6, gripper_link (8 entries).
  std::array<LinkInertia, 8> links;
  /// joint_1..joint_6 then gripper_joint (link_6 -> gripper_link), 7 entries.
  std::array<UrdfJoint, 7> urdf_joints;
  GripperConfig gripper;
  /// The collision model (kr210.yaml `collision`): link shapes and checked self pairs.
  RobotCollisionConfig collision;
};

/// Loads and validates a robot file (throws ConfigError naming file, key, line, column).
RobotConfig load_robot(const std::string& path);
/// The same from YAML text; `name` stands for the file in messages.
RobotConfig load_robot_from_string(const std::string& text, const std::string& name);
/// Path of the default robot file shipped in config/.
std::string default_robot_path();

/// gripper_link in base_link by the URDF chain (urdf_joints: translate to the origin, rotate
/// about the axis), independent of the DH table. load_robot checks that both chains agree.
/// noexcept, no allocation.
[[nodiscard]] kinematics::Pose urdf_forward(const RobotConfig& robot,
                                            const kinematics::JointVector& q) noexcept;

/// Every URDF link frame in base_link by the same chain: base_link (identity), link_1 .. link_6,
/// gripper_link, in the order of RobotConfig::links. noexcept, no allocation.
void urdf_link_frames(const RobotConfig& robot, const kinematics::JointVector& q,
                      std::array<kinematics::Pose, 8>& out) noexcept;

}  // namespace kr210::config
