#pragma once
/// Named tool and base frames (config/frames.yaml, section `frames:`), as a KRL programmer's
/// $TOOL and $BASE or RAPID's tooldata and wobjdata.
///
/// - A tool is the TCP pose relative to the flange: link_6 of the URDF (x along the tool axis).
///   The built-in tool `gripper` is gripper_link, the robot file's gripper_joint origin: with it
///   every pose is the gripper_link pose the kinematics has always used.
/// - A base is a work object's pose relative to the robot's base_link. The built-in base `robot`
///   is base_link itself.
///
/// Loading is set-up code (allocates, throws ConfigError). The pose helpers are noexcept and
/// allocation free.

#include "kr210/config/robot.hpp"
#include "kr210/kinematics/model.hpp"

#include <string>
#include <vector>

namespace kr210::config {

inline constexpr const char* kDefaultTool = "gripper";
inline constexpr const char* kDefaultBase = "robot";

/// What a tool carries (KRL $LOAD, RAPID loaddata): mass, centre of gravity in the flange (link_6)
/// and the principal moments of inertia about it along link_6's axes. Zero mass: no load.
struct Payload {
  double mass_kg = 0.0;
  Eigen::Vector3d cog_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d inertia_diag_kg_m2 = Eigen::Vector3d::Zero();
};

struct NamedFrame {
  std::string name;
  kinematics::Pose pose = kinematics::Pose::Identity();
  Payload payload;  ///< tools only (optional key `payload`); bases carry none
};

struct FramesConfig {
  std::vector<NamedFrame> tools;  ///< TCP in link_6 (the flange); `gripper` first
  std::vector<NamedFrame> bases;  ///< work object in base_link; `robot` first
  /// The frame of that name, or nullptr.
  [[nodiscard]] const NamedFrame* tool(const std::string& name) const noexcept;
  [[nodiscard]] const NamedFrame* base(const std::string& name) const noexcept;
};

/// The built-in frames only: tool `gripper` (gripper_joint's origin in link_6), base `robot`.
[[nodiscard]] FramesConfig default_frames(const RobotConfig& robot);
/// The built-in frames plus those of a frames file (top-level key `frames:` with `tools:` and
/// `bases:` lists of {name, xyz_m: [x, y, z], rpy_deg: [roll, pitch, yaw]}; a tool may add
/// payload: {mass_kg, cog_m: [x, y, z], inertia_diag_kg_m2: [ixx, iyy, izz]}). A name used twice,
/// or a file that redefines `gripper` or `robot`, is a ConfigError.
[[nodiscard]] FramesConfig load_frames(const std::string& path, const RobotConfig& robot);
[[nodiscard]] FramesConfig load_frames_from_string(const std::string& text, const std::string& name,
                                                   const RobotConfig& robot);
/// config/frames.yaml in default_config_dir().
[[nodiscard]] std::string default_frames_path();

/// One selected tool and base, in the form the kinematics needs.
struct ToolBase {
  /// TCP in gripper_link (what the kinematics' forward() returns): identity for `gripper`.
  kinematics::Pose tcp_in_gripper = kinematics::Pose::Identity();
  /// The base frame in base_link: identity for `robot`.
  kinematics::Pose base_in_robot = kinematics::Pose::Identity();
};

/// The ToolBase of a tool and a base of `frames` (the tool's pose in link_6 made relative to
/// gripper_link by the robot's gripper_joint). Throws std::invalid_argument naming the known
/// frames for an unknown name.
[[nodiscard]] ToolBase select_frames(const FramesConfig& frames, const RobotConfig& robot,
                                     const std::string& tool, const std::string& base);

/// TCP pose in the base frame from a gripper_link pose in base_link (from forward()).
[[nodiscard]] kinematics::Pose tcp_in_base(const ToolBase& frames,
                                           const kinematics::Pose& gripper_in_robot) noexcept;
/// TCP pose in base_link of a TCP pose given in the base frame.
[[nodiscard]] kinematics::Pose tcp_in_robot(const ToolBase& frames,
                                            const kinematics::Pose& tcp_in_base_frame) noexcept;
/// The gripper_link pose in base_link (what inverse() solves) that puts the TCP at a pose given
/// in the base frame.
[[nodiscard]] kinematics::Pose gripper_target(const ToolBase& frames,
                                              const kinematics::Pose& tcp_in_base_frame) noexcept;

}  // namespace kr210::config
