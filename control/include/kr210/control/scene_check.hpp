#pragma once
/// The one check of a planned motion against the scene: is the robot, with its gripper opening
/// and the object it holds, clear of the scene by the task's clearance, at one configuration and
/// over a whole path? Pick-and-place, the API's PTP and LIN moves, `kr210ctl plan` and `run` all
/// check through this class, with the same collision model (kr210::collision: every link, both
/// fingers, the held cylinder against the scene and the self-collision pairs) and the same
/// clearance and sample step (scene.yaml task.clearance, task.check_step).
///
///   control::SceneCheck check(robot, scene);
///   if (const auto hit = check.check_path(trajectory, carry)) hit->describe();
///   // "path too close to the shelf: the finger_left comes within 0.010 m of shelf.board_2
///   //  1.42 s into the motion (63 % of 2.25 s)"
///
/// A motion that starts closer than the clearance (after a collision, while recovering) is
/// refused at its start, or, with StartWithin::may_leave, judged by its clearance instead: it is
/// accepted when the smallest distance to the scene never falls along the path (it moves the arm
/// out) and, once clear, it stays clear.
///
/// Threads: set-up allocates; one thread at a time (the collision checker's workspace).
/// is_free and contact allocate nothing (the jog's check on the control thread uses them); the
/// others allocate (names, FCL's penetration depth).

#include "kr210/collision/collision.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/motion.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace kr210::control {

/// What the gripper carries during a motion.
struct Carry {
  double finger_q_m = 0.0;  ///< finger joint position (inward), both fingers
  bool holding = false;     ///< the cylinder is held (checked against the scene)
  /// Pose of the held cylinder's centre in gripper_link (its axis is the local z).
  Pose object_in_gripper = Pose::Identity();
};

/// The carries of a sequence by its gripper steps: `open` until a close, `lifting` for the first
/// motion after it (the cylinder still stands on its support: not checked), `holding` from the
/// next motion until an open.
struct SequenceCarries {
  Carry open;
  Carry lifting;
  Carry holding;
};

/// What a path that starts within the clearance may do.
enum class StartWithin : std::uint8_t {
  refuse,     ///< nothing: refused at its start (a planner's own paths)
  may_leave,  ///< move out: the smallest distance may not fall until clear (recovery)
};

/// A robot part closer than the clearance to a scene object (or another part).
struct Contact {
  std::string part;      ///< "gripper", "finger_left", "link_3", "held_object"
  std::string obstacle;  ///< "shelf.board_2", "shelf.upright_3", "floor", "bin", "link_1"
};

/// The smallest distance of one configuration to the scene and the pair that has it.
struct Clearance {
  Contact pair;
  double distance_m = 0.0;  ///< signed: negative is the penetration depth
  bool clear = false;       ///< distance_m >= the clearance
};

/// Where a path first comes too close.
struct PathContact {
  Contact contact;
  double clearance_m = 0.0;
  double t_s = 0.0;         ///< into the motion (the step of a sequence)
  double duration_s = 0.0;  ///< of that motion
  int step = -1;            ///< the step of a sequence, -1 for one trajectory
  Phase phase = Phase::user_motion;
  /// The motion started within the clearance and goes closer still (from start_distance_m to
  /// distance_m): refused while recovering.
  bool closer = false;
  double start_distance_m = 0.0;
  double distance_m = 0.0;
  /// Share of the motion [%] at t_s.
  [[nodiscard]] double percent() const noexcept {
    return duration_s > 0.0 ? 100.0 * t_s / duration_s : 0.0;
  }
  /// One line naming the part, the object, the clearance and where along the path.
  [[nodiscard]] std::string describe() const;
};

class SceneCheck {
 public:
  /// Clearance and sample step from the scene's task (clearance, check_step). Allocates.
  SceneCheck(const config::RobotConfig& robot, const config::SceneConfig& scene);
  SceneCheck(const SceneCheck&) = delete;
  SceneCheck& operator=(const SceneCheck&) = delete;

  [[nodiscard]] double clearance_m() const noexcept { return clearance_m_; }
  [[nodiscard]] double step_s() const noexcept { return step_s_; }

  [[nodiscard]] bool is_free(const JointVector& q, const Carry& carry, double clearance_m) noexcept;
  /// The first contact closer than clearance_m, if any.
  [[nodiscard]] std::optional<Contact> check(const JointVector& q, const Carry& carry,
                                             double clearance_m);
  /// check() without allocating, for the control thread: the names point into the collision
  /// model (valid as long as this check).
  [[nodiscard]] collision::Contact contact(const JointVector& q, const Carry& carry,
                                           double clearance_m) noexcept;
  /// The smallest distance over every checked pair at q, against the scene's clearance.
  [[nodiscard]] Clearance clearance(const JointVector& q, const Carry& carry);

  /// The trajectory sampled every step_s (and at its end) against the clearance: the first
  /// sample too close, or nothing when clear. A start within the clearance: see the header.
  [[nodiscard]] std::optional<PathContact> check_path(
      const Trajectory& trajectory, const Carry& carry,
      StartWithin start_within = StartWithin::refuse);
  /// Every motion step of a planned sequence, with the carry its gripper steps give it (each
  /// step's start within the clearance is refused).
  [[nodiscard]] std::optional<PathContact> check_sequence(const MotionSequence& planned,
                                                          const SequenceCarries& carries);

 private:
  /// Inner gap of the fingers [m] at the carry's finger position.
  [[nodiscard]] double opening(const Carry& carry) const noexcept {
    return gap_at_zero_m_ - 2.0 * carry.finger_q_m;
  }

  double gap_at_zero_m_;
  double clearance_m_;
  double step_s_;
  collision::World world_;
  collision::Checker checker_;
};

/// The open-gripper carry of a measured gripper opening (inner gap [m]), nothing held.
[[nodiscard]] Carry carry_at_opening(const config::RobotConfig& robot, double opening_m) noexcept;

}  // namespace kr210::control
