// Loader of the robot file (config/kr210.yaml): every value read through YamlNode, so every
// error names file, key path, line and column, what was found and what is allowed.
#include "kr210/config/robot.hpp"
#include "kr210/config/paths.hpp"

#include "collision_reader.hpp"
#include "kr210/config/yaml_reader.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <cmath>
#include <sstream>

namespace kr210::config {
namespace {

using kinematics::deg_to_rad;
using kinematics::JointVector;
using kinematics::kNumJoints;

// Sanity bounds: a value outside is a typo (a misplaced decimal point), not a KR210.
constexpr double kMaxLength = 10.0;          // [m]
constexpr double kMaxAngleDeg = 360.0;       // DH angles
constexpr double kMaxJointLimitDeg = 540.0;  // IK tries q and q +- 360 deg: 3 pi covers them
constexpr double kMaxVelocityDegS = 3600.0;  // [deg/s]
constexpr double kMaxAcceleration = 1000.0;  // [rad/s^2]
constexpr double kMaxJerk = 100000.0;        // [rad/s^3]
constexpr double kMaxMass = 10000.0;         // [kg]
constexpr double kMaxInertia = 100000.0;     // [kg m^2]
constexpr double kMaxEffort = 1e6;           // [N m] or [N]
constexpr double kMaxThreshold = 0.1;        // singularity thresholds [rad] or [m]
// The URDF chain and the DH table must agree to this [m] and [rad].
constexpr double kChainTolerance = 1e-6;

std::string format(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

double positive(const YamlNode& node, double max) {
  const double value = node.as_positive();
  if (value > max) {
    node.fail(node.text(), "a number > 0 and <= " + format(max));
  }
  return value;
}

Eigen::Vector3d read_vector3(const YamlNode& node, double min, double max) {
  const auto items = node.items(3);
  return {items[0].as_double(min, max), items[1].as_double(min, max), items[2].as_double(min, max)};
}

Eigen::Vector3d read_positive_vector3(const YamlNode& node, double max) {
  const auto items = node.items(3);
  return {positive(items[0], max), positive(items[1], max), positive(items[2], max)};
}

JointVector read_joints(const YamlNode& node, double min, double max) {
  const auto items = node.items(kNumJoints);
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i) {
    v[i] = items[static_cast<std::size_t>(i)].as_double(min, max);
  }
  return v;
}

JointVector read_positive_joints(const YamlNode& node, double max) {
  const auto items = node.items(kNumJoints);
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i) {
    v[i] = positive(items[static_cast<std::size_t>(i)], max);
  }
  return v;
}

kinematics::DhRow read_dh_row(const YamlNode& node) {
  node.expect_keys({"alpha_deg", "a_m", "d_m", "theta_offset_deg"});
  kinematics::DhRow row;
  row.alpha_rad = deg_to_rad(node["alpha_deg"].as_double(-kMaxAngleDeg, kMaxAngleDeg));
  row.a_m = node["a_m"].as_double(-kMaxLength, kMaxLength);
  row.d_m = node["d_m"].as_double(-kMaxLength, kMaxLength);
  row.theta_offset_rad =
      deg_to_rad(node["theta_offset_deg"].as_double(-kMaxAngleDeg, kMaxAngleDeg));
  return row;
}

void read_kinematics(const YamlNode& node, kinematics::RobotModel& model) {
  node.expect_keys({"dh", "tool", "dh_to_urdf_rpy_deg"});
  const YamlNode dh = node["dh"];
  const auto rows = dh.items(kNumJoints);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    model.joints[i] = read_dh_row(rows[i]);
  }
  model.tool = read_dh_row(node["tool"]);
  const YamlNode rpy = node["dh_to_urdf_rpy_deg"];
  rpy.expect_keys({"roll", "pitch", "yaw"});
  model.dh_to_urdf =
      kinematics::rotation_from_rpy(deg_to_rad(rpy["roll"].as_double(-kMaxAngleDeg, kMaxAngleDeg)),
                                    deg_to_rad(rpy["pitch"].as_double(-kMaxAngleDeg, kMaxAngleDeg)),
                                    deg_to_rad(rpy["yaw"].as_double(-kMaxAngleDeg, kMaxAngleDeg)));
  if (!kinematics::opw_parameters(model)) {
    dh.fail("a DH table the closed-form IK cannot solve",
            "the KR210 structure: alpha_deg 0, -90, 0, -90, 90, -90; a_m of rows 0-1, 4-5, 5-6 "
            "and the tool 0; d_m of rows 4-5 and 5-6 0; tool alpha_deg 0; rows 2-3 a_m > 0");
  }
}

void read_limits(const YamlNode& node, kinematics::JointLimits& limits) {
  node.expect_keys(
      {"lower_deg", "upper_deg", "velocity_deg_s", "acceleration_rad_s2", "jerk_rad_s3"});
  const JointVector lower = read_joints(node["lower_deg"], -kMaxJointLimitDeg, kMaxJointLimitDeg);
  const YamlNode upper_node = node["upper_deg"];
  const JointVector upper = read_joints(upper_node, -kMaxJointLimitDeg, kMaxJointLimitDeg);
  const auto upper_items = upper_node.items(kNumJoints);
  for (int i = 0; i < kNumJoints; ++i) {
    if (!(lower[i] < upper[i])) {
      upper_items[static_cast<std::size_t>(i)].fail(
          "upper " + format(upper[i]) + " deg not above lower " + format(lower[i]) +
              " deg (joint_" + std::to_string(i + 1) + ")",
          "upper_deg[" + std::to_string(i) + "] > lower_deg[" + std::to_string(i) + "]");
    }
    limits.lower_rad[i] = deg_to_rad(lower[i]);
    limits.upper_rad[i] = deg_to_rad(upper[i]);
  }
  const JointVector velocity_deg_s = read_positive_joints(node["velocity_deg_s"], kMaxVelocityDegS);
  for (int i = 0; i < kNumJoints; ++i) {
    limits.velocity_rad_s[i] = deg_to_rad(velocity_deg_s[i]);
  }
  limits.acceleration_rad_s2 = read_positive_joints(node["acceleration_rad_s2"], kMaxAcceleration);
  limits.jerk_rad_s3 = read_positive_joints(node["jerk_rad_s3"], kMaxJerk);
}

void read_ik(const YamlNode& node, kinematics::RobotModel& model) {
  node.expect_keys({"selection_weights", "wrist_singularity_rad", "shoulder_singularity_m",
                    "elbow_singularity_rad"});
  const YamlNode weights = node["selection_weights"];
  model.selection_weights = read_joints(weights, 0.0, 1e6);
  if (!(model.selection_weights.sum() > 0.0)) {
    weights.fail("all weights 0", "weights >= 0, at least one > 0");
  }
  model.wrist_singularity_rad = positive(node["wrist_singularity_rad"], kMaxThreshold);
  model.shoulder_singularity_m = positive(node["shoulder_singularity_m"], kMaxThreshold);
  model.elbow_singularity_rad = positive(node["elbow_singularity_rad"], kMaxThreshold);
}

void expect_name(const YamlNode& node, const std::string& expected, const std::string& order) {
  const YamlNode name = node["name"];
  if (name.as_string() != expected) {
    name.fail(name.text(), "'" + expected + "' (entries in the order " + order + ")");
  }
}

void read_links(const YamlNode& node, std::array<LinkInertia, 8>& links) {
  const auto items = node.items(static_cast<int>(links.size()));
  const std::string order = "base_link, link_1 .. link_6, gripper_link";
  for (std::size_t i = 0; i < items.size(); ++i) {
    const YamlNode& item = items[i];
    item.expect_keys({"name", "mass_kg", "com_m", "inertia_diag_kg_m2"});
    const std::string name = i == 0                  ? "base_link"
                             : i == items.size() - 1 ? "gripper_link"
                                                     : "link_" + std::to_string(i);
    expect_name(item, name, order);
    LinkInertia& link = links[i];
    link.name = name;
    link.mass_kg = positive(item["mass_kg"], kMaxMass);
    link.com_m = read_vector3(item["com_m"], -kMaxLength, kMaxLength);
    const YamlNode inertia = item["inertia_diag_kg_m2"];
    link.inertia_diag_kg_m2 = read_positive_vector3(inertia, kMaxInertia);
    // Principal moments of a real body obey the triangle inequality (ODE relies on it).
    const Eigen::Vector3d& m = link.inertia_diag_kg_m2;
    const double slack = 1e-12 * m.sum();
    if (m.x() > m.y() + m.z() + slack || m.y() > m.x() + m.z() + slack ||
        m.z() > m.x() + m.y() + slack) {
      inertia.fail("moments " + format(m.x()) + ", " + format(m.y()) + ", " + format(m.z()),
                   "principal moments of a physical body: each <= the sum of the other two");
    }
  }
}

void read_urdf_joints(const YamlNode& node, std::array<UrdfJoint, 7>& joints) {
  const auto items = node.items(static_cast<int>(joints.size()));
  const std::string order = "joint_1 .. joint_6, gripper_joint";
  for (std::size_t i = 0; i < items.size(); ++i) {
    const YamlNode& item = items[i];
    item.expect_keys({"name", "origin_m", "axis", "effort_limit_n_m"});
    const bool fixed = i == items.size() - 1;
    const std::string name = fixed ? "gripper_joint" : "joint_" + std::to_string(i + 1);
    expect_name(item, name, order);
    UrdfJoint& joint = joints[i];
    joint.name = name;
    joint.origin_m = read_vector3(item["origin_m"], -kMaxLength, kMaxLength);
    const YamlNode axis = item["axis"];
    joint.axis = read_vector3(axis, -1.0, 1.0);
    if (std::abs(joint.axis.norm() - 1.0) > 1e-9) {
      axis.fail("a vector of length " + format(joint.axis.norm()), "a unit vector");
    }
    const YamlNode effort = item["effort_limit_n_m"];
    joint.effort_limit = fixed ? effort.as_double(0.0, kMaxEffort) : positive(effort, kMaxEffort);
  }
}

void read_gripper(const YamlNode& node, GripperConfig& g) {
  node.expect_keys({"finger_lower_m", "finger_upper_m", "finger_velocity_m_s", "finger_effort_n",
                    "finger_damping", "finger_mass_kg", "gap_at_zero_m", "open_command_m",
                    "close_command_m", "friction_mu", "base_box_m", "finger_box_m",
                    "right_finger_origin_m", "left_finger_origin_m"});
  constexpr double kMaxTravel = 1.0;  // [m]
  g.finger_lower_m = node["finger_lower_m"].as_double(-kMaxTravel, kMaxTravel);
  const YamlNode upper = node["finger_upper_m"];
  g.finger_upper_m = upper.as_double(-kMaxTravel, kMaxTravel);
  if (!(g.finger_lower_m < g.finger_upper_m)) {
    upper.fail("upper " + format(g.finger_upper_m) + " m not above lower " +
                   format(g.finger_lower_m) + " m",
               "finger_upper_m > finger_lower_m");
  }
  g.finger_velocity_m_s = positive(node["finger_velocity_m_s"], 10.0);
  g.finger_effort_n = positive(node["finger_effort_n"], kMaxEffort);
  g.finger_damping = node["finger_damping"].as_double(0.0, 1e6);
  g.finger_mass_kg = positive(node["finger_mass_kg"], kMaxMass);
  g.gap_at_zero_m = positive(node["gap_at_zero_m"], kMaxTravel);
  g.open_command_m = node["open_command_m"].as_double(g.finger_lower_m, g.finger_upper_m);
  const YamlNode close = node["close_command_m"];
  g.close_command_m = close.as_double(g.finger_lower_m, g.finger_upper_m);
  if (!(g.close_command_m > g.open_command_m)) {
    close.fail(close.text(), "a close command above open_command_m (positive q closes)");
  }
  g.friction_mu = node["friction_mu"].as_double(0.0, 1000.0);
  g.base_box_m = read_positive_vector3(node["base_box_m"], kMaxLength);
  g.finger_box_m = read_positive_vector3(node["finger_box_m"], kMaxLength);
  g.right_finger_origin_m = read_vector3(node["right_finger_origin_m"], -kMaxLength, kMaxLength);
  g.left_finger_origin_m = read_vector3(node["left_finger_origin_m"], -kMaxLength, kMaxLength);
}

// Both descriptions drive one arm (the simulator uses the URDF chain, the controller the DH
// table): a change to one without the other is refused here rather than found on the robot.
void check_chains_agree(const YamlNode& urdf_node, const RobotConfig& robot) {
  const JointVector probes[] = {
      JointVector::Zero(),
      (JointVector() << 0.3, -0.4, 0.5, -0.6, 0.7, -0.8).finished(),
      (JointVector() << -1.1, 0.9, -1.3, 1.7, -0.5, 2.3).finished(),
      (JointVector() << 2.5, 0.2, 0.8, -2.9, 1.9, 0.4).finished(),
  };
  for (const JointVector& q : probes) {
    const kinematics::Pose dh = kinematics::forward(robot.model, q);
    const kinematics::Pose urdf = urdf_forward(robot, q);
    const double position = (dh.translation() - urdf.translation()).norm();
    const double rotation = (dh.linear() - urdf.linear()).norm();
    if (!(position <= kChainTolerance && rotation <= kChainTolerance)) {
      std::ostringstream found;
      found << "a URDF chain that differs from the DH table by " << position << " m, " << rotation
            << " (rotation) at q = [" << q.transpose() << "] rad";
      urdf_node.fail(found.str(), "urdf_joints and kinematics describing the same arm (within " +
                                      format(kChainTolerance) + ")");
    }
  }
}

// The top-level keys: checked while parsing (a file of unknown keys fails at its first line) and
// again by expect_keys.
constexpr std::string_view kRobotKeys[] = {"kinematics",  "limits",  "ik",       "links",
                                           "urdf_joints", "gripper", "collision"};

RobotConfig read_robot(const YamlNode& root) {
  root.expect_keys(kRobotKeys);
  RobotConfig robot;
  read_kinematics(root["kinematics"], robot.model);
  read_limits(root["limits"], robot.model.limits);
  read_ik(root["ik"], robot.model);
  read_links(root["links"], robot.links);
  const YamlNode urdf = root["urdf_joints"];
  read_urdf_joints(urdf, robot.urdf_joints);
  read_gripper(root["gripper"], robot.gripper);
  check_chains_agree(urdf, robot);
  robot.collision = read_robot_collision(root["collision"]);
  return robot;
}

}  // namespace

RobotConfig load_robot(const std::string& path) {
  return read_robot(YamlNode::load_file(path, kRobotKeys));
}

RobotConfig load_robot_from_string(const std::string& text, const std::string& name) {
  return read_robot(YamlNode::load_string(text, name, kRobotKeys));
}

std::string default_robot_path() {
  return default_config_dir() + "/kr210.yaml";
}

void urdf_link_frames(const RobotConfig& robot, const kinematics::JointVector& q,
                      std::array<kinematics::Pose, 8>& out) noexcept {
  kinematics::Pose t = kinematics::Pose::Identity();
  out[0] = t;
  for (std::size_t i = 0; i < robot.urdf_joints.size(); ++i) {
    const UrdfJoint& joint = robot.urdf_joints[i];
    t.translate(joint.origin_m);
    if (i < static_cast<std::size_t>(kNumJoints)) {
      t.rotate(Eigen::AngleAxisd(q[static_cast<int>(i)], joint.axis));
    }
    out[i + 1] = t;
  }
}

kinematics::Pose urdf_forward(const RobotConfig& robot, const kinematics::JointVector& q) noexcept {
  std::array<kinematics::Pose, 8> frames;
  urdf_link_frames(robot, q, frames);
  return frames.back();
}

}  // namespace kr210::config
