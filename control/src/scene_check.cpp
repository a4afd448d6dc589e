// The configuration check of the pick-and-place over kr210::collision (FCL, every link, the
// fingers, the held cylinder, the whole scene, the self-collision pairs).
#include "scene_check.hpp"

namespace kr210::control::detail {

SceneCheck::SceneCheck(const config::RobotConfig& robot, const config::SceneConfig& scene)
    : gap_at_zero_m_(robot.gripper.gap_at_zero_m), world_(robot, scene), checker_(world_) {}

bool SceneCheck::is_free(const kinematics::JointVector& q, const Carry& carry,
                         double clearance_m) noexcept {
  return checker_.is_free(q, opening(carry), carry.holding ? &carry.object_in_gripper : nullptr,
                          clearance_m);
}

std::optional<Contact> SceneCheck::check(const kinematics::JointVector& q, const Carry& carry,
                                         double clearance_m) {
  const collision::Contact c = checker_.check(
      q, opening(carry), carry.holding ? &carry.object_in_gripper : nullptr, clearance_m);
  if (!c.collides) {
    return std::nullopt;
  }
  return Contact{c.part, c.other};
}

}  // namespace kr210::control::detail
