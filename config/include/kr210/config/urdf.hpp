#pragma once
/// The configured robot as a URDF document, for RViz, Foxglove, MoveIt or any URDF reader.
///
/// Links base_link, link_1 .. link_6, gripper_link and the two fingers, each with its inertial
/// (mass, centre of mass, diagonal inertia) and its collision shape as URDF primitives (box,
/// cylinder; a capsule as a cylinder and two spheres); revolute joint_1 .. joint_6 with the
/// robot file's origins, axes and position, velocity and effort limits; gripper_joint fixed; the
/// finger joints prismatic. Every tool and base frame of `frames` that is not built in is a fixed
/// link: `tool_NAME` on link_6, `base_NAME` on base_link. Set-up code: allocates.

#include "kr210/config/frames.hpp"
#include "kr210/config/robot.hpp"

#include <string>

namespace kr210::config {

/// The URDF text (XML, numbers to 17 significant digits so that a reader's forward kinematics
/// agrees with the model to rounding).
[[nodiscard]] std::string urdf_text(const RobotConfig& robot, const FramesConfig& frames);

}  // namespace kr210::config
