// Loader of the frames file (config/frames.yaml) and the tool/base pose arithmetic.
#include "kr210/config/frames.hpp"

#include "kr210/config/paths.hpp"
#include "kr210/config/yaml_reader.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <stdexcept>

namespace kr210::config {
namespace {

using kinematics::Pose;

constexpr double kMaxFrameOffsetM = 50.0;  // a work object beyond this is a unit mistake
constexpr double kMaxFrameAngleDeg = 360.0;

constexpr double kMaxPayloadKg = 1000.0;       // the KR210 carries 210 kg
constexpr double kMaxPayloadInertia = 1000.0;  // [kg m^2]

Payload read_payload(const YamlNode& node) {
  node.expect_keys({"mass_kg", "cog_m", "inertia_diag_kg_m2"});
  Payload p;
  p.mass_kg = node["mass_kg"].as_double(0.0, kMaxPayloadKg);
  const auto cog = node["cog_m"].items(3);
  const auto inertia = node["inertia_diag_kg_m2"].items(3);
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    p.cog_m[i] = cog[k].as_double(-kMaxFrameOffsetM, kMaxFrameOffsetM);
    p.inertia_diag_kg_m2[i] = inertia[k].as_double(0.0, kMaxPayloadInertia);
  }
  return p;
}

Pose read_frame_pose(const YamlNode& node, bool tool) {
  if (tool) {
    node.expect_keys({"name", "xyz_m", "rpy_deg", "payload"});
  } else {
    node.expect_keys({"name", "xyz_m", "rpy_deg"});
  }
  const auto xyz = node["xyz_m"].items(3);
  const auto rpy = node["rpy_deg"].items(3);
  Pose pose = Pose::Identity();
  for (int i = 0; i < 3; ++i) {
    pose.translation()[i] =
        xyz[static_cast<std::size_t>(i)].as_double(-kMaxFrameOffsetM, kMaxFrameOffsetM);
  }
  double angle[3];
  for (int i = 0; i < 3; ++i) {
    angle[i] = kinematics::deg_to_rad(
        rpy[static_cast<std::size_t>(i)].as_double(-kMaxFrameAngleDeg, kMaxFrameAngleDeg));
  }
  pose.linear() = kinematics::rotation_from_rpy(angle[0], angle[1], angle[2]);
  return pose;
}

void read_frame_list(const YamlNode& list, std::vector<NamedFrame>& out, bool tools) {
  for (const YamlNode& item : list.items()) {
    const YamlNode name_node = item["name"];
    const std::string name = name_node.as_string();
    if (name.empty() || name.find_first_of(" \t\n/\\\"'") != std::string::npos) {
      name_node.fail("'" + name + "'", "a non-empty name without spaces, quotes or slashes");
    }
    for (const NamedFrame& known : out) {
      if (known.name == name) {
        name_node.fail("'" + name + "' (defined before, or built in)", "a new name");
      }
    }
    NamedFrame frame{name, read_frame_pose(item, tools), {}};
    if (tools) {
      if (const auto payload = item.get("payload")) {
        frame.payload = read_payload(*payload);
      }
    }
    out.push_back(std::move(frame));
  }
}

constexpr std::string_view kFramesKeys[] = {"frames"};

FramesConfig read_frames(const YamlNode& root, const RobotConfig& robot) {
  root.expect_keys(kFramesKeys);
  FramesConfig frames = default_frames(robot);
  const YamlNode section = root["frames"];
  section.expect_keys({"tools", "bases"});
  if (const auto tools = section.get("tools")) {
    read_frame_list(*tools, frames.tools, true);
  }
  if (const auto bases = section.get("bases")) {
    read_frame_list(*bases, frames.bases, false);
  }
  return frames;
}

std::string names(const std::vector<NamedFrame>& frames) {
  std::string out;
  for (const NamedFrame& f : frames) {
    out += (out.empty() ? "" : ", ") + f.name;
  }
  return out;
}

}  // namespace

const NamedFrame* FramesConfig::tool(const std::string& name) const noexcept {
  for (const NamedFrame& f : tools) {
    if (f.name == name) {
      return &f;
    }
  }
  return nullptr;
}

const NamedFrame* FramesConfig::base(const std::string& name) const noexcept {
  for (const NamedFrame& f : bases) {
    if (f.name == name) {
      return &f;
    }
  }
  return nullptr;
}

FramesConfig default_frames(const RobotConfig& robot) {
  FramesConfig frames;
  Pose gripper = Pose::Identity();
  gripper.translation() = robot.urdf_joints[6].origin_m;  // gripper_joint: link_6 -> gripper_link
  frames.tools.push_back({kDefaultTool, gripper, {}});
  frames.bases.push_back({kDefaultBase, Pose::Identity(), {}});
  return frames;
}

FramesConfig load_frames(const std::string& path, const RobotConfig& robot) {
  return read_frames(YamlNode::load_file(path, kFramesKeys), robot);
}

FramesConfig load_frames_from_string(const std::string& text, const std::string& name,
                                     const RobotConfig& robot) {
  return read_frames(YamlNode::load_string(text, name, kFramesKeys), robot);
}

std::string default_frames_path() {
  return default_config_dir() + "/frames.yaml";
}

ToolBase select_frames(const FramesConfig& frames, const RobotConfig& robot,
                       const std::string& tool, const std::string& base) {
  const NamedFrame* t = frames.tool(tool);
  if (t == nullptr) {
    throw std::invalid_argument("unknown tool '" + tool + "' (known: " + names(frames.tools) + ")");
  }
  const NamedFrame* b = frames.base(base);
  if (b == nullptr) {
    throw std::invalid_argument("unknown base '" + base + "' (known: " + names(frames.bases) + ")");
  }
  Pose gripper_in_flange = Pose::Identity();
  gripper_in_flange.translation() = robot.urdf_joints[6].origin_m;
  ToolBase out;
  out.tcp_in_gripper = gripper_in_flange.inverse(Eigen::Isometry) * t->pose;
  out.base_in_robot = b->pose;
  return out;
}

Pose tcp_in_base(const ToolBase& frames, const Pose& gripper_in_robot) noexcept {
  return frames.base_in_robot.inverse(Eigen::Isometry) * gripper_in_robot * frames.tcp_in_gripper;
}

Pose tcp_in_robot(const ToolBase& frames, const Pose& tcp_in_base_frame) noexcept {
  return frames.base_in_robot * tcp_in_base_frame;
}

Pose gripper_target(const ToolBase& frames, const Pose& tcp_in_base_frame) noexcept {
  return frames.base_in_robot * tcp_in_base_frame * frames.tcp_in_gripper.inverse(Eigen::Isometry);
}

}  // namespace kr210::config
