#pragma once
/// kr210::collision, the front door: collision queries of the KR210 against itself and the scene
/// with FCL, over the one collision model of config/ (collision_model.hpp) that the simulator
/// uses too.
///
///   const collision::World world(robot, scene);    // once: shapes, scene objects, checked pairs
///   collision::Checker checker(world);             // one per thread (its own workspace)
///   if (!checker.is_free(q, opening_m, nullptr, 0.01)) ...
///   const collision::Contact c = checker.check(q, opening_m, &object_in_gripper, 0.01);
///   // c.collides, c.part ("link_3"), c.other ("shelf.board_2"), c.distance_m
///
/// What is checked: every moving robot part (link_1 .. link_6, gripper, finger_right,
/// finger_left) against every scene shape (floor, shelf boards and uprights, bin, obstacles); the
/// self-collision pairs of kr210.yaml `collision.self_pairs`; and, when given, the held object
/// (the scene's target cylinder, axis = local z) against the scene and link_1 .. link_6 (it is
/// in contact with the gripper and the fingers by design). base_link is static: it is checked
/// against the moving parts only.
///
/// Threads: a World is immutable after construction and may be shared; a Checker is used by one
/// thread at a time. Construction allocates; queries are noexcept and do not allocate, except
/// distance() on a penetrating pair (FCL's libccd penetration depth allocates).

#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>
#include <memory>
#include <string>

namespace kr210::collision {

using JointVector = Eigen::Matrix<double, 6, 1>;
using Pose = Eigen::Isometry3d;

/// The result of a query: free, or the first pair found closer than the clearance.
struct Contact {
  bool collides = false;
  const char* part = "";   ///< robot part ("link_3", "finger_left") or "held_object"
  const char* other = "";  ///< scene shape ("shelf.board_2", "bin") or robot part
  /// Signed distance of that pair [m] (negative: penetration depth); for check() with clearance
  /// 0 only its sign is known (-0.0 when colliding). distance(): the smallest over all pairs.
  double distance_m = std::numeric_limits<double>::infinity();
};

class World {
 public:
  /// Copies what it needs from both configs (they need not outlive the World). Allocates.
  World(const config::RobotConfig& robot, const config::SceneConfig& scene);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;

  /// Number of scene shapes and their names (index order of config::scene_shapes).
  [[nodiscard]] int scene_shape_count() const noexcept;
  [[nodiscard]] const std::string& scene_shape_name(int index) const;

  struct Impl;
  [[nodiscard]] const Impl& impl() const noexcept { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

class Checker {
 public:
  /// Keeps a reference to `world` (it must outlive the checker). Allocates the workspace.
  explicit Checker(const World& world);
  ~Checker();
  Checker(const Checker&) = delete;
  Checker& operator=(const Checker&) = delete;
  Checker(Checker&&) noexcept;
  Checker& operator=(Checker&&) noexcept;

  /// The first pair (robot parts against the scene, then self pairs, then the held object)
  /// closer than `clearance_m` [m] (0: touching or penetrating) at joints `q` [rad] with the
  /// fingers at `gripper_opening_m` (inner gap [m]). `held_object_in_gripper`: the held object's
  /// pose in gripper_link, or nullptr when nothing is held.
  [[nodiscard]] Contact check(const JointVector& q, double gripper_opening_m,
                              const Pose* held_object_in_gripper, double clearance_m) noexcept;
  /// check(...).collides == false, for a planner's state validity.
  [[nodiscard]] bool is_free(const JointVector& q, double gripper_opening_m,
                             const Pose* held_object_in_gripper, double clearance_m) noexcept;
  /// The smallest signed distance [m] over every checked pair and that pair (collides when
  /// below 0; the penetration depth then comes from FCL's libccd EPA, which allocates).
  [[nodiscard]] Contact distance(const JointVector& q, double gripper_opening_m,
                                 const Pose* held_object_in_gripper) noexcept;

  struct Workspace;

 private:
  const World* world_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace kr210::collision
