// The collision model as data: kr210.yaml `collision`, scene.yaml `obstacles`, and the shapes
// of the robot and the scene built from them (see collision_model.hpp).
#include "kr210/config/collision_model.hpp"

#include "collision_reader.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"

#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

namespace kr210::config {
namespace {

constexpr double kMaxLinkExtent = 5.0;  // [m] a link shape farther than this is a typo
constexpr double kWorld = 20.0;         // [m] as in scene.cpp

constexpr std::array<const char*, kRobotParts> kPartNames = {
    "base_link", "link_1", "link_2",  "link_3",       "link_4",
    "link_5",    "link_6", "gripper", "finger_right", "finger_left",
};

std::string format(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

Eigen::Vector3d read_vector3(const YamlNode& node, double min, double max) {
  const auto items = node.items(3);
  return {items[0].as_double(min, max), items[1].as_double(min, max), items[2].as_double(min, max)};
}

double positive(const YamlNode& node, double max) {
  const double value = node.as_positive();
  if (value > max) {
    node.fail(node.text(), "a number > 0 and <= " + format(max));
  }
  return value;
}

Shape read_link_shape(const YamlNode& node) {
  const std::string kind = node["shape"].as_choice({"box", "capsule", "cylinder"});
  if (kind == "box") {
    node.expect_keys({"name", "shape", "center_m", "size_m"});
    const YamlNode size = node["size_m"];
    const auto sides = size.items(3);
    return box_shape(read_vector3(node["center_m"], -kMaxLinkExtent, kMaxLinkExtent),
                     {positive(sides[0], kMaxLinkExtent), positive(sides[1], kMaxLinkExtent),
                      positive(sides[2], kMaxLinkExtent)});
  }
  node.expect_keys({"name", "shape", "p0_m", "p1_m", "radius_m"});
  const Eigen::Vector3d p0 = read_vector3(node["p0_m"], -kMaxLinkExtent, kMaxLinkExtent);
  const YamlNode p1_node = node["p1_m"];
  const Eigen::Vector3d p1 = read_vector3(p1_node, -kMaxLinkExtent, kMaxLinkExtent);
  const double radius = positive(node["radius_m"], kMaxLinkExtent);
  const ShapeKind shape_kind = kind == "capsule" ? ShapeKind::capsule : ShapeKind::cylinder;
  // A capsule may be a sphere (p0 = p1); a cylinder needs a length.
  if (shape_kind == ShapeKind::cylinder && !((p1 - p0).norm() > 1e-6)) {
    p1_node.fail(p1_node.text() + " (equal to p0_m)", "a cylinder end other than p0_m");
  }
  return segment_shape(shape_kind, p0, p1, radius);
}

RobotPart read_part(const YamlNode& node) {
  const std::string name = node.as_string();
  for (int i = 0; i < kRobotParts; ++i) {
    if (name == kPartNames[static_cast<std::size_t>(i)]) {
      return static_cast<RobotPart>(i);
    }
  }
  node.fail("'" + name + "'",
            "a robot part: base_link, link_1 .. link_6, gripper, finger_right, finger_left");
}

// Two parts whose frames are joined by one joint always overlap there (collision.md section 3).
bool adjacent(RobotPart a, RobotPart b) {
  const int i = static_cast<int>(a);
  const int j = static_cast<int>(b);
  const int lo = std::min(i, j);
  const int hi = std::max(i, j);
  if (hi <= static_cast<int>(RobotPart::gripper)) {
    return hi - lo == 1;  // base-l1 .. l5-l6, l6-gripper
  }
  // The fingers slide on the gripper base.
  return lo == static_cast<int>(RobotPart::gripper);
}

}  // namespace

const char* part_name(RobotPart part) noexcept {
  return part_name(static_cast<int>(part));
}

const char* part_name(int part) noexcept {
  if (part < 0 || part >= kRobotParts) {
    return "unknown";
  }
  return kPartNames[static_cast<std::size_t>(part)];
}

Shape segment_shape(ShapeKind kind, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                    double radius_m) {
  Shape shape;
  shape.kind = kind;
  shape.radius_m = radius_m;
  const Eigen::Vector3d axis = p1 - p0;
  shape.length_m = axis.norm();
  shape.pose.translation() = 0.5 * (p0 + p1);
  if (shape.length_m > 0.0) {
    shape.pose.linear() =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  }
  return shape;
}

Shape box_shape(const Eigen::Vector3d& center, const Eigen::Vector3d& size) {
  Shape shape;
  shape.kind = ShapeKind::box;
  shape.pose.translation() = center;
  shape.size_m = size;
  return shape;
}

RobotCollisionConfig read_robot_collision(const YamlNode& node) {
  node.expect_keys({"links", "self_pairs"});
  RobotCollisionConfig out;
  const auto links = node["links"].items(kLinkShapes);
  for (std::size_t i = 0; i < links.size(); ++i) {
    const YamlNode name = links[i]["name"];
    if (name.as_string() != kPartNames[i]) {
      name.fail(name.text(), std::string("'") + kPartNames[i] +
                                 "' (entries in the order base_link, link_1 .. link_6)");
    }
    out.links[i] = read_link_shape(links[i]);
  }
  std::set<std::pair<int, int>> seen;
  for (const auto& item : node["self_pairs"].items()) {
    const auto pair = item.items(2);
    const RobotPart a = read_part(pair[0]);
    const RobotPart b = read_part(pair[1]);
    // Appended piece by piece: GCC 12 at -O3 reports a false -Wrestrict (PR 105329) for the
    // operator+ chain of the same string.
    std::string shown = "[";
    shown += pair[0].text();
    shown += ", ";
    shown += pair[1].text();
    shown += "]";
    if (a == b || adjacent(a, b)) {
      item.fail(shown,
                "two parts that are not the same or adjacent (adjacent parts always "
                "touch at their joint and are never checked)");
    }
    const std::pair<int, int> key{std::min(static_cast<int>(a), static_cast<int>(b)),
                                  std::max(static_cast<int>(a), static_cast<int>(b))};
    if (!seen.insert(key).second) {
      item.fail(shown + " (listed twice)", "each pair once");
    }
    out.self_pairs.push_back({a, b});
  }
  return out;
}

std::vector<ObstacleConfig> read_obstacles(const YamlNode& node) {
  std::vector<ObstacleConfig> out;
  std::set<std::string> names;
  for (const auto& item : node.items()) {
    const YamlNode name_node = item["name"];
    const std::string name = name_node.as_string();
    bool valid = !name.empty();
    for (const char c : name) {
      valid = valid && ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-');
    }
    if (!valid) {
      name_node.fail("'" + name + "'", "a name of a-z, 0-9, '_' and '-'");
    }
    if (!names.insert(name).second) {
      name_node.fail("'" + name + "' (a second obstacle of that name)", "a unique name");
    }
    const std::string kind = item["shape"].as_choice({"box", "cylinder"});
    ObstacleConfig obstacle;
    obstacle.name = name;
    if (kind == "box") {
      item.expect_keys({"name", "shape", "center", "size", "rpy"});
      const auto sides = item["size"].items(3);
      obstacle.shape = box_shape(
          read_vector3(item["center"], -kWorld, kWorld),
          {positive(sides[0], kWorld), positive(sides[1], kWorld), positive(sides[2], kWorld)});
    } else {
      item.expect_keys({"name", "shape", "center", "radius", "length", "rpy"});
      obstacle.shape.kind = ShapeKind::cylinder;
      obstacle.shape.pose.translation() = read_vector3(item["center"], -kWorld, kWorld);
      obstacle.shape.radius_m = positive(item["radius"], kWorld);
      obstacle.shape.length_m = positive(item["length"], kWorld);
    }
    // Orientation R = Rz(yaw) Ry(pitch) Rx(roll) [rad]; absent = upright, axis-aligned.
    if (const auto rpy_node = item.get("rpy")) {
      const Eigen::Vector3d rpy =
          read_vector3(*rpy_node, -2.0 * std::numbers::pi, 2.0 * std::numbers::pi);
      obstacle.shape.pose.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                                         .toRotationMatrix();
    }
    out.push_back(std::move(obstacle));
  }
  return out;
}

std::array<Shape, kRobotParts> robot_shapes(const RobotConfig& robot) {
  std::array<Shape, kRobotParts> out{};
  for (int i = 0; i < kLinkShapes; ++i) {
    out[static_cast<std::size_t>(i)] = robot.collision.links[static_cast<std::size_t>(i)];
  }
  const GripperConfig& g = robot.gripper;
  out[static_cast<std::size_t>(RobotPart::gripper)] =
      box_shape(Eigen::Vector3d::Zero(), g.base_box_m);
  out[static_cast<std::size_t>(RobotPart::finger_right)] =
      box_shape(g.right_finger_origin_m, g.finger_box_m);
  out[static_cast<std::size_t>(RobotPart::finger_left)] =
      box_shape(g.left_finger_origin_m, g.finger_box_m);
  return out;
}

void robot_shape_poses(const RobotConfig& robot, const std::array<Shape, kRobotParts>& shapes,
                       const Eigen::Matrix<double, 6, 1>& q, double finger_q,
                       std::array<Eigen::Isometry3d, kRobotParts>& out) noexcept {
  // The URDF chain (every origin has rpy = 0): translate to the joint, rotate about its axis.
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();
  out[0] = shapes[0].pose;
  for (int i = 0; i < 6; ++i) {
    const UrdfJoint& joint = robot.urdf_joints[static_cast<std::size_t>(i)];
    frame.translation() += frame.linear() * joint.origin_m;
    frame.linear() = frame.linear() * Eigen::AngleAxisd(q[i], joint.axis).toRotationMatrix();
    out[static_cast<std::size_t>(i + 1)] = frame * shapes[static_cast<std::size_t>(i + 1)].pose;
  }
  frame.translation() += frame.linear() * robot.urdf_joints[6].origin_m;
  const auto gripper = static_cast<std::size_t>(RobotPart::gripper);
  out[gripper] = frame * shapes[gripper].pose;
  // Positive finger q closes: the right finger (negative y) moves +y, the left one -y.
  for (const auto& [part, sign] :
       {std::pair{RobotPart::finger_right, 1.0}, std::pair{RobotPart::finger_left, -1.0}}) {
    const auto p = static_cast<std::size_t>(part);
    Eigen::Isometry3d pose = shapes[p].pose;
    pose.translation().y() += sign * finger_q;
    out[p] = frame * pose;
  }
}

std::vector<SceneShape> scene_shapes(const SceneConfig& scene) {
  std::vector<SceneShape> out;
  Shape floor;
  floor.kind = ShapeKind::half_space;
  out.push_back({"floor", SceneSurface::floor, floor, scene.bin.friction});
  const auto boxes = scene.shelf.boxes();
  const std::size_t boards = scene.shelf.board_tops_m.size();
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const std::string name = i < boards ? "shelf.board_" + std::to_string(i + 1)
                                        : "shelf.upright_" + std::to_string(i - boards + 1);
    out.push_back({name, SceneSurface::shelf, box_shape(boxes[i].center_m, boxes[i].size_m),
                   scene.shelf.friction});
  }
  const BinConfig& bin = scene.bin;
  const double side = 2.0 * bin.outer_radius_m;
  out.push_back({"bin", SceneSurface::bin,
                 box_shape({bin.center_xy_m.x(), bin.center_xy_m.y(),
                            bin.bottom_z_m + 0.5 * bin.floor_thickness_m},
                           {side, side, bin.floor_thickness_m}),
                 bin.friction});
  const double thickness = bin.outer_radius_m - bin.inner_radius_m;
  const double mid_radius = 0.5 * (bin.inner_radius_m + bin.outer_radius_m);
  const double half_angle = std::numbers::pi / bin.wall_segments;
  // Segments long enough to close the polygon at the outer radius.
  const double length = 2.0 * bin.outer_radius_m * std::tan(half_angle);
  for (int i = 0; i < bin.wall_segments; ++i) {
    const double angle = 2.0 * half_angle * i;
    Shape wall = box_shape(
        {bin.center_xy_m.x() + mid_radius * std::cos(angle),
         bin.center_xy_m.y() + mid_radius * std::sin(angle), bin.bottom_z_m + 0.5 * bin.height_m},
        {thickness, length, bin.height_m});
    wall.pose.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    out.push_back({"bin", SceneSurface::bin, wall, bin.friction});
  }
  for (const ObstacleConfig& obstacle : scene.obstacles) {
    out.push_back({"obstacle." + obstacle.name, SceneSurface::obstacle, obstacle.shape,
                   scene.shelf.friction});
  }
  return out;
}

}  // namespace kr210::config
