#pragma once
// The configuration check the pick-and-place plans against: is the robot, with its gripper
// opening and the object it holds, clear of the scene by a margin? Internal to control.
//
// Today this checks the gripper box, both fingers and the held cylinder against the shelf boxes
// and the floor; it is the seam where the full-arm checker of kr210::collision plugs in (same
// shape: is_free for the planner, check naming the contact for a refusal).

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
  std::string part;      ///< "gripper", "right finger", "link 3", "held cylinder"
  std::string obstacle;  ///< "board 2", "upright 3", "floor"
};

/// Set-up allocates; is_free and check allocate nothing but the returned names and may be called
/// from several threads at once (the object is immutable).
class SceneCheck {
 public:
  SceneCheck(const config::RobotConfig& robot, const config::SceneConfig& scene);

  [[nodiscard]] bool is_free(const kinematics::JointVector& q, const Carry& carry,
                             double clearance_m) const noexcept;
  /// The first contact closer than clearance_m, if any.
  [[nodiscard]] std::optional<Contact> check(const kinematics::JointVector& q, const Carry& carry,
                                             double clearance_m) const;

 private:
  /// Index of the first part/obstacle pair closer than the margin, or -1.
  [[nodiscard]] int first_contact(const kinematics::JointVector& q, const Carry& carry,
                                  double clearance_m, int& obstacle) const noexcept;

  const config::RobotConfig& robot_;
  const config::SceneConfig& scene_;
  std::vector<config::AlignedBox> boxes_;
  std::size_t boards_ = 0;
};

}  // namespace kr210::control::detail
