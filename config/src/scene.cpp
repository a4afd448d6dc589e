#include "kr210/config/scene.hpp"
#include "kr210/config/paths.hpp"

#include "collision_reader.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <numbers>
#include <sstream>

namespace kr210::config {
namespace {

Eigen::Vector3d read_vector3(const YamlNode& node, double min, double max) {
  const auto items = node.items(3);
  return {items[0].as_double(min, max), items[1].as_double(min, max), items[2].as_double(min, max)};
}

constexpr double kWorld = 20.0;  // no coordinate of this scene lies farther than this [m]

ShelfConfig read_shelf(const YamlNode& node) {
  node.expect_keys({"front_x", "back_x", "bottom_z", "top_z", "board_thickness", "board_tops",
                    "uprights_y", "friction"});
  ShelfConfig shelf;
  shelf.front_x_m = node["front_x"].as_double(-kWorld, kWorld);
  shelf.back_x_m = node["back_x"].as_double(-kWorld, kWorld);
  if (shelf.back_x_m <= shelf.front_x_m) {
    node["back_x"].fail(node["back_x"].text(), "a value greater than front_x");
  }
  shelf.bottom_z_m = node["bottom_z"].as_double(-kWorld, kWorld);
  shelf.top_z_m = node["top_z"].as_double(-kWorld, kWorld);
  if (shelf.top_z_m <= shelf.bottom_z_m) {
    node["top_z"].fail(node["top_z"].text(), "a value greater than bottom_z");
  }
  shelf.board_thickness_m = node["board_thickness"].as_double(0.001, 1.0);
  double previous = shelf.bottom_z_m;
  for (const auto& item : node["board_tops"].items()) {
    const double top = item.as_double(shelf.bottom_z_m, shelf.top_z_m);
    if (top - shelf.board_thickness_m < previous - 1e-9) {
      item.fail(item.text(), "ascending board tops at least board_thickness apart, above bottom_z");
    }
    shelf.board_tops_m.push_back(top);
    previous = top;
  }
  if (shelf.board_tops_m.size() < 2) {
    node["board_tops"].fail("fewer than 2 boards", "at least one board and the roof");
  }
  double previous_y = -kWorld;
  for (const auto& item : node["uprights_y"].items()) {
    const auto pair = item.items(2);
    const double y_min = pair[0].as_double(-kWorld, kWorld);
    const double y_max = pair[1].as_double(-kWorld, kWorld);
    if (y_max <= y_min || y_min < previous_y) {
      item.fail(item.text(), "[y_min, y_max] with y_min < y_max, ascending, not overlapping");
    }
    shelf.uprights_y_m.push_back({y_min, y_max});
    previous_y = y_max;
  }
  if (shelf.uprights_y_m.size() < 2) {
    node["uprights_y"].fail("fewer than 2 uprights", "at least 2 (one bay)");
  }
  shelf.friction = node["friction"].as_double(0.0, 100.0);
  return shelf;
}

BinConfig read_bin(const YamlNode& node) {
  node.expect_keys({"center_xy", "bottom_z", "inner_radius", "outer_radius", "height",
                    "floor_thickness", "wall_segments", "friction"});
  BinConfig bin;
  const auto xy = node["center_xy"].items(2);
  bin.center_xy_m = {xy[0].as_double(-kWorld, kWorld), xy[1].as_double(-kWorld, kWorld)};
  bin.bottom_z_m = node["bottom_z"].as_double(-kWorld, kWorld);
  bin.inner_radius_m = node["inner_radius"].as_double(0.05, 5.0);
  bin.outer_radius_m = node["outer_radius"].as_double(0.05, 5.0);
  if (bin.outer_radius_m <= bin.inner_radius_m) {
    node["outer_radius"].fail(node["outer_radius"].text(), "a value greater than inner_radius");
  }
  bin.height_m = node["height"].as_double(0.05, 5.0);
  bin.floor_thickness_m = node["floor_thickness"].as_double(0.001, bin.height_m);
  bin.wall_segments = static_cast<int>(node["wall_segments"].as_int(6, 64));
  bin.friction = node["friction"].as_double(0.0, 100.0);
  return bin;
}

TargetConfig read_target(const YamlNode& node) {
  node.expect_keys({"radius", "length", "mass", "friction", "spawn_locations"});
  TargetConfig target;
  target.radius_m = node["radius"].as_double(0.005, 1.0);
  target.length_m = node["length"].as_double(0.01, 2.0);
  target.mass_kg = node["mass"].as_double(0.001, 100.0);
  target.friction = node["friction"].as_double(0.0, 100.0);
  for (const auto& item : node["spawn_locations"].items()) {
    target.spawn_locations_m.push_back(read_vector3(item, -kWorld, kWorld));
  }
  if (target.spawn_locations_m.empty()) {
    node["spawn_locations"].fail("an empty list", "at least one location");
  }
  return target;
}

// home_joints is where every run starts and ends: outside the robot's limits the first move is
// refused only once the backend is up, so the scene is checked against the robot here.
void check_home_within_limits(const YamlNode& home, const TaskConfig& task,
                              const kinematics::JointLimits& limits) {
  const auto items = home.items(6);
  for (int i = 0; i < 6; ++i) {
    const double q = task.home_joints_rad[i];
    if (q < limits.lower_rad[i] || q > limits.upper_rad[i]) {
      constexpr double kDeg = 180.0 / std::numbers::pi;
      std::ostringstream found;
      found << items[static_cast<std::size_t>(i)].text() << " rad for joint_" << (i + 1) << " ("
            << q * kDeg << " deg)";
      std::ostringstream range;
      range << "joint_" << (i + 1) << " within its limits [" << limits.lower_rad[i] << ", "
            << limits.upper_rad[i] << "] rad ([" << limits.lower_rad[i] * kDeg << ", "
            << limits.upper_rad[i] * kDeg << "] deg, limits in the robot file)";
      items[static_cast<std::size_t>(i)].fail(found.str(), range.str());
    }
  }
}

TaskConfig read_task(const YamlNode& node, const kinematics::JointLimits* limits) {
  node.expect_keys({"home_joints", "grasp_offset", "pregrasp_backoff", "lift", "withdraw",
                    "drop_position", "bin_via_offset", "via_blend", "release_retreat", "clearance",
                    "check_step", "grasp_timeout", "settle_time"});
  TaskConfig task;
  const auto home = node["home_joints"].items(6);
  for (int i = 0; i < 6; ++i) {
    task.home_joints_rad[i] = home[static_cast<std::size_t>(i)].as_double(-7.0, 7.0);
  }
  if (limits != nullptr) {
    check_home_within_limits(node["home_joints"], task, *limits);
  }
  task.grasp_offset_m = read_vector3(node["grasp_offset"], -1.0, 1.0);
  task.pregrasp_backoff_m = node["pregrasp_backoff"].as_double(0.0, 2.0);
  task.lift_m = node["lift"].as_double(0.0, 1.0);
  task.withdraw_m = node["withdraw"].as_double(0.0, 2.0);
  task.drop_position_m = read_vector3(node["drop_position"], -kWorld, kWorld);
  task.bin_via_offset_m = read_vector3(node["bin_via_offset"], -2.0, 2.0);
  task.via_blend_s = node["via_blend"].as_double(0.0, 5.0);
  task.release_retreat_m = node["release_retreat"].as_double(0.0, 2.0);
  task.clearance_m = node["clearance"].as_double(0.0, 0.5);
  task.check_step_s = node["check_step"].as_double(0.0005, 0.5);
  task.grasp_timeout_s = node["grasp_timeout"].as_double(0.1, 60.0);
  task.settle_time_s = node["settle_time"].as_double(0.0, 60.0);
  return task;
}

PhysicsConfig read_physics(const YamlNode& node) {
  node.expect_keys({"step", "solver_iterations", "position_gain", "effort_scale",
                    "realtime_max_steps", "contact_erp", "contact_cfm", "max_correcting_velocity",
                    "rolling_friction", "gripper_stop_velocity", "gripper_stop_time",
                    "gripper_loss_gap"});
  PhysicsConfig physics;
  physics.step_s = node["step"].as_double(1e-5, 0.01);
  physics.solver_iterations = static_cast<int>(node["solver_iterations"].as_int(1, 1000));
  physics.position_gain_1_s = node["position_gain"].as_double(0.0, 10000.0);
  physics.effort_scale = node["effort_scale"].as_double(0.01, 100.0);
  physics.realtime_max_steps = static_cast<int>(node["realtime_max_steps"].as_int(1, 1000));
  physics.contact_erp = node["contact_erp"].as_double(0.0, 1.0);
  physics.contact_cfm = node["contact_cfm"].as_double(0.0, 1.0);
  physics.max_correcting_velocity_m_s = node["max_correcting_velocity"].as_double(0.0, 100.0);
  physics.rolling_friction_m = node["rolling_friction"].as_double(0.0, 0.1);
  physics.gripper_stop_velocity_m_s = node["gripper_stop_velocity"].as_double(1e-6, 1.0);
  physics.gripper_stop_time_s = node["gripper_stop_time"].as_double(0.0, 10.0);
  physics.gripper_loss_gap_m = node["gripper_loss_gap"].as_double(0.0005, 0.1);
  return physics;
}

// The top-level keys: checked while parsing (a file of unknown keys fails at its first line) and
// again by expect_keys.
constexpr std::string_view kSceneKeys[] = {"shelf", "bin",        "target",
                                           "task",  "simulation", "obstacles"};

SceneConfig read_scene(const YamlNode& root, const kinematics::JointLimits* limits) {
  root.expect_keys(kSceneKeys);
  SceneConfig scene;
  scene.shelf = read_shelf(root["shelf"]);
  scene.bin = read_bin(root["bin"]);
  scene.target = read_target(root["target"]);
  scene.task = read_task(root["task"], limits);
  scene.physics = read_physics(root["simulation"]);
  if (const auto obstacles = root.get("obstacles")) {
    scene.obstacles = read_obstacles(*obstacles);
  }
  return scene;
}

}  // namespace

std::vector<AlignedBox> ShelfConfig::boxes() const {
  std::vector<AlignedBox> out;
  if (uprights_y_m.empty()) {
    return out;  // a default-constructed scene (no shelf loaded): nothing to build on
  }
  const double depth = back_x_m - front_x_m;
  const double center_x = 0.5 * (front_x_m + back_x_m);
  const double y_min = uprights_y_m.front()[0];
  const double y_max = uprights_y_m.back()[1];
  for (const double top : board_tops_m) {
    out.push_back({Eigen::Vector3d(center_x, 0.5 * (y_min + y_max), top - 0.5 * board_thickness_m),
                   Eigen::Vector3d(depth, y_max - y_min, board_thickness_m)});
  }
  for (const auto& upright : uprights_y_m) {
    out.push_back(
        {Eigen::Vector3d(center_x, 0.5 * (upright[0] + upright[1]), 0.5 * (bottom_z_m + top_z_m)),
         Eigen::Vector3d(depth, upright[1] - upright[0], top_z_m - bottom_z_m)});
  }
  return out;
}

std::vector<ShelfBay> shelf_bays(const ShelfConfig& shelf) {
  std::vector<ShelfBay> bays;
  for (std::size_t level = 0; level + 1 < shelf.board_tops_m.size(); ++level) {
    for (std::size_t i = 0; i + 1 < shelf.uprights_y_m.size(); ++i) {
      bays.push_back({shelf.uprights_y_m[i][1], shelf.uprights_y_m[i + 1][0],
                      shelf.board_tops_m[level],
                      shelf.board_tops_m[level + 1] - shelf.board_thickness_m});
    }
  }
  return bays;
}

SceneConfig load_scene(const std::string& path) {
  return read_scene(YamlNode::load_file(path, kSceneKeys), nullptr);
}

SceneConfig load_scene_from_string(const std::string& text, const std::string& name) {
  return read_scene(YamlNode::load_string(text, name, kSceneKeys), nullptr);
}

SceneConfig load_scene(const std::string& path, const RobotConfig& robot) {
  return read_scene(YamlNode::load_file(path, kSceneKeys), &robot.model.limits);
}

SceneConfig load_scene_from_string(const std::string& text, const std::string& name,
                                   const RobotConfig& robot) {
  return read_scene(YamlNode::load_string(text, name, kSceneKeys), &robot.model.limits);
}

std::string default_scene_path() {
  return default_config_dir() + "/scene.yaml";
}

}  // namespace kr210::config
