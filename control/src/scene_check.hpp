#pragma once
// The configuration check the pick-and-place plans against: is the robot, with its gripper
// opening and the object it holds, clear of the scene by a margin? Internal to control.
//
// An adapter over kr210::collision's Checker (every link, both fingers, the held cylinder against
// the scene and the self-collision pairs) in the terms of the task: finger position and what is
// carried.

#include "kr210/collision/collision.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/kinematics/model.hpp"

#include <optional>
#include <string>
#include <vector>

namespace kr210::control::detail {

/// What the gripper carries during a motion.
struct Carry {
  double finger_q_m = 0.0;  ///< finger joint position (inward), both fingers
  bool holding = false;     ///< the cylinder is held (checked against the scene)
  /// Pose of the held cylinder's centre in gripper_link (its axis is the local z).
  kinematics::Pose object_in_gripper = kinematics::Pose::Identity();
};

struct Contact {
  std::string part;      ///< "gripper", "finger_left", "link_3", "held_object"
  std::string obstacle;  ///< "shelf.board_2", "shelf.upright_3", "floor", "bin", "link_1"
};

/// Set-up allocates; is_free allocates nothing, check only the returned names. One thread at a
/// time (the collision checker's workspace).
class SceneCheck {
 public:
  SceneCheck(const config::RobotConfig& robot, const config::SceneConfig& scene);
  SceneCheck(const SceneCheck&) = delete;
  SceneCheck& operator=(const SceneCheck&) = delete;

  [[nodiscard]] bool is_free(const kinematics::JointVector& q, const Carry& carry,
                             double clearance_m) noexcept;
  /// The first contact closer than clearance_m, if any.
  [[nodiscard]] std::optional<Contact> check(const kinematics::JointVector& q, const Carry& carry,
                                             double clearance_m);

 private:
  /// Inner gap of the fingers [m] at the carry's finger position.
  [[nodiscard]] double opening(const Carry& carry) const noexcept {
    return gap_at_zero_m_ - 2.0 * carry.finger_q_m;
  }

  double gap_at_zero_m_;
  collision::World world_;
  collision::Checker checker_;
};

}  // namespace kr210::control::detail
