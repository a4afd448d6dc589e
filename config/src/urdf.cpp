// The URDF writer: the robot file's URDF facts (urdf_joints, links, gripper, collision) as XML.
#include "kr210/config/urdf.hpp"

#include "kr210/config/collision_model.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>
#include <tuple>

namespace kr210::config {
namespace {

std::string num(double value) {
  // The shortest of 15, 16, 17 significant digits that reads back as the same double.
  char buffer[40];
  for (const int digits : {15, 16, 17}) {
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, value == 0.0 ? 0.0 : value);
    if (std::strtod(buffer, nullptr) == value) {
      break;
    }
  }
  return buffer;
}

std::string vec(const Eigen::Vector3d& v) {
  return num(v.x()) + " " + num(v.y()) + " " + num(v.z());
}

/// XML attribute text: names are checked by the loaders, this keeps the document well formed.
std::string escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string origin(const Eigen::Isometry3d& pose) {
  return "<origin xyz=\"" + vec(pose.translation()) + "\" rpy=\"" +
         vec(kinematics::rpy_from_rotation(pose.linear())) + "\"/>";
}

std::string origin(const Eigen::Vector3d& xyz) {
  return "<origin xyz=\"" + vec(xyz) + "\" rpy=\"0 0 0\"/>";
}

void collision(std::string& out, const Shape& shape) {
  const auto element = [&out](const Eigen::Isometry3d& pose, const std::string& geometry) {
    out += "    <collision>\n      " + origin(pose) + "\n      <geometry>" + geometry +
           "</geometry>\n    </collision>\n";
  };
  switch (shape.kind) {
    case ShapeKind::box:
      element(shape.pose, "<box size=\"" + vec(shape.size_m) + "\"/>");
      break;
    case ShapeKind::cylinder:
      element(shape.pose, "<cylinder radius=\"" + num(shape.radius_m) + "\" length=\"" +
                              num(shape.length_m) + "\"/>");
      break;
    case ShapeKind::capsule: {
      // URDF has no capsule: the cylinder between the cap centres and a sphere on each.
      element(shape.pose, "<cylinder radius=\"" + num(shape.radius_m) + "\" length=\"" +
                              num(shape.length_m) + "\"/>");
      for (const double end : {-0.5, 0.5}) {
        Eigen::Isometry3d cap = shape.pose;
        cap.translation() += shape.pose.linear().col(2) * (end * shape.length_m);
        element(cap, "<sphere radius=\"" + num(shape.radius_m) + "\"/>");
      }
      break;
    }
    case ShapeKind::half_space:
      break;  // scene only, never on the robot
  }
}

void inertial(std::string& out, double mass_kg, const Eigen::Vector3d& com_m,
              const Eigen::Vector3d& diag_kg_m2) {
  out += "    <inertial>\n      " + origin(com_m) + "\n      <mass value=\"" + num(mass_kg) +
         "\"/>\n      <inertia ixx=\"" + num(diag_kg_m2.x()) + "\" ixy=\"0\" ixz=\"0\" iyy=\"" +
         num(diag_kg_m2.y()) + "\" iyz=\"0\" izz=\"" + num(diag_kg_m2.z()) +
         "\"/>\n    </inertial>\n";
}

void fixed_joint(std::string& out, const std::string& name, const std::string& parent,
                 const std::string& child, const Eigen::Isometry3d& pose) {
  out += "  <joint name=\"" + escape(name) + "\" type=\"fixed\">\n    <parent link=\"" +
         escape(parent) + "\"/>\n    <child link=\"" + escape(child) + "\"/>\n    " + origin(pose) +
         "\n  </joint>\n";
}

}  // namespace

std::string urdf_text(const RobotConfig& robot, const FramesConfig& frames) {
  const std::array<Shape, kRobotParts> shapes = robot_shapes(robot);
  const GripperConfig& g = robot.gripper;
  std::string out =
      "<?xml version=\"1.0\"?>\n"
      "<!-- KUKA KR210 as configured (kr210ctl model urdf): links, inertias, collision\n"
      "     primitives, joints and limits from the robot file; tool_* and base_* links are the\n"
      "     frames file's tool and base frames. Units m, kg, kg m^2, rad, rad/s, N m, N. -->\n"
      "<robot name=\"kr210\">\n";
  for (std::size_t i = 0; i < robot.links.size(); ++i) {
    const LinkInertia& link = robot.links[i];
    out += "  <link name=\"" + escape(link.name) + "\">\n";
    inertial(out, link.mass_kg, link.com_m, link.inertia_diag_kg_m2);
    // Collision shapes: links 0..6 have their own; the gripper base sits on gripper_link.
    if (i < static_cast<std::size_t>(kLinkShapes)) {
      collision(out, shapes[i]);
    } else {
      collision(out, shapes[static_cast<std::size_t>(RobotPart::gripper)]);
    }
    out += "  </link>\n";
  }
  const auto& lim = robot.model.limits;
  const std::string parents[] = {"base_link", "link_1", "link_2", "link_3",
                                 "link_4",    "link_5", "link_6"};
  for (int i = 0; i < kinematics::kNumJoints; ++i) {
    const UrdfJoint& joint = robot.urdf_joints[static_cast<std::size_t>(i)];
    out += "  <joint name=\"" + escape(joint.name) + "\" type=\"revolute\">\n    <parent link=\"" +
           parents[i] + "\"/>\n    <child link=\"" +
           escape(robot.links[static_cast<std::size_t>(i + 1)].name) + "\"/>\n    " +
           origin(joint.origin_m) + "\n    <axis xyz=\"" + vec(joint.axis) +
           "\"/>\n    <limit lower=\"" + num(lim.lower_rad[i]) + "\" upper=\"" +
           num(lim.upper_rad[i]) + "\" effort=\"" + num(joint.effort_limit) + "\" velocity=\"" +
           num(lim.velocity_rad_s[i]) + "\"/>\n  </joint>\n";
  }
  const UrdfJoint& gripper_joint = robot.urdf_joints[6];
  Eigen::Isometry3d gripper_origin = Eigen::Isometry3d::Identity();
  gripper_origin.translation() = gripper_joint.origin_m;
  fixed_joint(out, gripper_joint.name, "link_6", robot.links[7].name, gripper_origin);
  // The fingers: prismatic along y of gripper_link, positive q closes (right +y, left -y). The
  // inertia is the finger box's, its mass the robot file's.
  const Eigen::Vector3d b = g.finger_box_m;
  const Eigen::Vector3d finger_inertia =
      g.finger_mass_kg / 12.0 *
      Eigen::Vector3d(b.y() * b.y() + b.z() * b.z(), b.x() * b.x() + b.z() * b.z(),
                      b.x() * b.x() + b.y() * b.y());
  for (const auto& [side, part, sign] : {std::tuple{"right", RobotPart::finger_right, 1.0},
                                         std::tuple{"left", RobotPart::finger_left, -1.0}}) {
    const std::string link = std::string(side) + "_gripper_finger_link";
    const Shape& shape = shapes[static_cast<std::size_t>(part)];
    Shape local = shape;
    local.pose.translation().setZero();  // the box is centred on the finger joint
    out += "  <link name=\"" + link + "\">\n";
    inertial(out, g.finger_mass_kg, Eigen::Vector3d::Zero(), finger_inertia);
    collision(out, local);
    out += "  </link>\n";
    out += "  <joint name=\"" + std::string(side) +
           "_gripper_finger_joint\" type=\"prismatic\">\n    <parent link=\"" +
           escape(robot.links[7].name) + "\"/>\n    <child link=\"" + link + "\"/>\n    " +
           origin(shape.pose.translation()) + "\n    <axis xyz=\"0 " + num(sign) +
           " 0\"/>\n    <limit lower=\"" + num(g.finger_lower_m) + "\" upper=\"" +
           num(g.finger_upper_m) + "\" effort=\"" + num(g.finger_effort_n) + "\" velocity=\"" +
           num(g.finger_velocity_m_s) + "\"/>\n    <dynamics damping=\"" + num(g.finger_damping) +
           "\"/>\n  </joint>\n";
  }
  for (const NamedFrame& tool : frames.tools) {
    if (tool.name == kDefaultTool) {
      continue;  // gripper_link itself
    }
    out += "  <link name=\"tool_" + escape(tool.name) + "\"/>\n";
    fixed_joint(out, "tool_" + tool.name + "_joint", "link_6", "tool_" + tool.name, tool.pose);
  }
  for (const NamedFrame& base : frames.bases) {
    if (base.name == kDefaultBase) {
      continue;  // base_link itself
    }
    out += "  <link name=\"base_" + escape(base.name) + "\"/>\n";
    fixed_joint(out, "base_" + base.name + "_joint", "base_link", "base_" + base.name, base.pose);
  }
  out += "</robot>\n";
  return out;
}

}  // namespace kr210::config
