#pragma once
/// The collision model of the robot and of the scene as plain data: primitive shapes with names,
/// shared by the collision checker (collision/, FCL) and the simulator (sim_backend/, ODE), so
/// that the planner and the physics see the same geometry.
///
/// - Robot: one shape per link (base_link, link_1 .. link_6) from kr210.yaml `collision.links`,
///   the gripper base and both fingers from the `gripper` boxes, and the self-collision pairs
///   that are checked (`collision.self_pairs`; every other pair never is).
/// - Scene: the floor, the shelf's boards and uprights, the bin's floor and wall segments and the
///   `obstacles:` of scene.yaml, each with a stable name ("floor", "shelf.board_2", "bin",
///   "obstacle.pillar").
///
/// Set-up code: the builders allocate. robot_shape_poses is noexcept and allocation free.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace kr210::config {

struct RobotConfig;
struct SceneConfig;

enum class ShapeKind : std::uint8_t {
  box,         ///< full sides size_m, centred on pose, along pose's axes
  capsule,     ///< along pose's z: length_m between the cap centres, radius_m
  cylinder,    ///< along pose's z: full length length_m, radius_m
  half_space,  ///< everything below pose's xy plane (the floor)
};

/// One primitive, placed by `pose` in the frame it belongs to.
struct Shape {
  ShapeKind kind = ShapeKind::box;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  ///< box only
  double radius_m = 0.0;                             ///< capsule, cylinder
  double length_m = 0.0;                             ///< capsule, cylinder
};

/// A capsule or cylinder along the segment p0 -> p1 (its pose puts local z on the segment).
[[nodiscard]] Shape segment_shape(ShapeKind kind, const Eigen::Vector3d& p0,
                                  const Eigen::Vector3d& p1, double radius_m);
/// An axis-aligned box centred at `center`.
[[nodiscard]] Shape box_shape(const Eigen::Vector3d& center, const Eigen::Vector3d& size);

/// The robot's collision parts in a fixed order (the index of each in every array below).
enum class RobotPart : std::uint8_t {
  base_link,
  link_1,
  link_2,
  link_3,
  link_4,
  link_5,
  link_6,
  gripper,
  finger_right,
  finger_left,
};
inline constexpr int kRobotParts = 10;
inline constexpr int kLinkShapes = 7;  ///< base_link .. link_6: the `collision.links` entries
/// "base_link", "link_1" .. "link_6", "gripper", "finger_right", "finger_left".
[[nodiscard]] const char* part_name(RobotPart part) noexcept;
[[nodiscard]] const char* part_name(int part) noexcept;

struct PartPair {
  RobotPart a = RobotPart::base_link;
  RobotPart b = RobotPart::base_link;
};

/// kr210.yaml `collision`: the link shapes in their URDF link frames and the checked pairs.
struct RobotCollisionConfig {
  std::array<Shape, kLinkShapes> links{};
  std::vector<PartPair> self_pairs;  ///< checked for self-collision (adjacent links never)
};

/// Every robot part's shape in the frame it moves with: links in their URDF link frames, the
/// gripper base in gripper_link, each finger in gripper_link at finger q = 0 (robot_shape_poses
/// adds the finger travel).
[[nodiscard]] std::array<Shape, kRobotParts> robot_shapes(const RobotConfig& robot);

/// World (base_link) pose of every part's shape at joints `q` [rad] and finger joint `finger_q`
/// [m] (positive closes, see GripperConfig). `shapes` from robot_shapes. noexcept, no allocation.
void robot_shape_poses(const RobotConfig& robot, const std::array<Shape, kRobotParts>& shapes,
                       const Eigen::Matrix<double, 6, 1>& q, double finger_q,
                       std::array<Eigen::Isometry3d, kRobotParts>& out) noexcept;

/// What a scene shape is, for friction and contact handling in the simulator.
enum class SceneSurface : std::uint8_t { floor, shelf, bin, obstacle };

struct SceneShape {
  std::string
      name;  ///< "floor", "shelf.board_1" (lowest) .. "shelf.upright_4", "bin", "obstacle.<name>"
  SceneSurface surface = SceneSurface::shelf;
  Shape shape;  ///< in base_link
  double friction = 0.6;
};

/// The static scene as shapes, in a fixed order: floor, boards (bottom up, the roof last),
/// uprights (by y), bin floor, bin wall segments, obstacles in file order.
[[nodiscard]] std::vector<SceneShape> scene_shapes(const SceneConfig& scene);

}  // namespace kr210::config
