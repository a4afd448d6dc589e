// The one scene check of planned motions over kr210::collision (FCL, every link, the fingers,
// the held cylinder, the whole scene, the self-collision pairs): configurations, paths, sequences.
#include "kr210/control/scene_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace kr210::control {
namespace {

/// A start within the clearance may move out: the smallest distance may not fall along the path
/// by more than this [m] (FCL's penetration depth is an estimate that jitters by a fraction of
/// a millimetre from sample to sample).
constexpr double kCloserToleranceM = 2e-4;

}  // namespace

std::string PathContact::describe() const {
  char buffer[480];
  const char* what = contact.obstacle.rfind("shelf", 0) == 0 ? "shelf" : "scene";
  // A sequence's step has a phase; one motion is where it is along its path.
  char where[160];
  if (step >= 0) {
    std::snprintf(where, sizeof where, "during %s (%.2f s into the step, %.0f %% of its %.2f s)",
                  phase_name(phase), t_s, percent(), duration_s);
  } else {
    std::snprintf(where, sizeof where, "%.2f s into the motion (%.0f %% of its %.2f s)", t_s,
                  percent(), duration_s);
  }
  if (closer) {
    std::snprintf(buffer, sizeof buffer,
                  "path goes closer to the %s: the %s is %.1f mm from %s at the start (within the "
                  "%.3f m clearance) and %.1f mm %s; only motions that increase the clearance "
                  "are accepted",
                  what, contact.part.c_str(), 1e3 * start_distance_m, contact.obstacle.c_str(),
                  clearance_m, 1e3 * distance_m, where);
  } else {
    std::snprintf(buffer, sizeof buffer,
                  "path too close to the %s: the %s comes within %.3f m of %s %s", what,
                  contact.part.c_str(), clearance_m, contact.obstacle.c_str(), where);
  }
  return buffer;
}

SceneCheck::SceneCheck(const config::RobotConfig& robot, const config::SceneConfig& scene)
    : gap_at_zero_m_(robot.gripper.gap_at_zero_m),
      clearance_m_(scene.task.clearance_m),
      step_s_(scene.task.check_step_s),
      world_(robot, scene),
      checker_(world_) {}

bool SceneCheck::is_free(const JointVector& q, const Carry& carry, double clearance_m) noexcept {
  return checker_.is_free(q, opening(carry), carry.holding ? &carry.object_in_gripper : nullptr,
                          clearance_m);
}

std::optional<Contact> SceneCheck::check(const JointVector& q, const Carry& carry,
                                         double clearance_m) {
  const collision::Contact c = checker_.check(
      q, opening(carry), carry.holding ? &carry.object_in_gripper : nullptr, clearance_m);
  if (!c.collides) {
    return std::nullopt;
  }
  return Contact{c.part, c.other};
}

collision::Contact SceneCheck::contact(const JointVector& q, const Carry& carry,
                                       double clearance_m) noexcept {
  return checker_.check(q, opening(carry), carry.holding ? &carry.object_in_gripper : nullptr,
                        clearance_m);
}

Clearance SceneCheck::clearance(const JointVector& q, const Carry& carry) {
  const collision::Contact c =
      checker_.distance(q, opening(carry), carry.holding ? &carry.object_in_gripper : nullptr);
  Clearance out;
  out.pair = Contact{c.part, c.other};
  out.distance_m = c.distance_m;
  out.clear = c.distance_m >= clearance_m_;
  return out;
}

std::optional<PathContact> SceneCheck::check_path(const Trajectory& trajectory, const Carry& carry,
                                                  StartWithin start_within) {
  const double duration = trajectory.duration_s();
  const int samples = static_cast<int>(std::ceil(duration / step_s_));
  JointState sample;
  trajectory.sample(0.0, sample);
  // Recovering: the start is within the clearance; the smallest distance must not fall until
  // the arm is clear.
  bool leaving = start_within == StartWithin::may_leave && !is_free(sample.q, carry, clearance_m_);
  double start_distance = 0.0;
  double last_distance = 0.0;
  if (leaving) {
    start_distance = last_distance = clearance(sample.q, carry).distance_m;
  }
  for (int k = 0; k <= samples; ++k) {
    const double t = std::min(duration, k * step_s_);
    trajectory.sample(t, sample);
    if (is_free(sample.q, carry, clearance_m_)) {
      leaving = false;
      continue;
    }
    PathContact hit;
    hit.clearance_m = clearance_m_;
    hit.t_s = t;
    hit.duration_s = duration;
    if (leaving) {
      const Clearance c = clearance(sample.q, carry);
      if (c.distance_m >= last_distance - kCloserToleranceM) {
        last_distance = std::max(last_distance, c.distance_m);
        continue;
      }
      hit.contact = c.pair;
      hit.closer = true;
      hit.start_distance_m = start_distance;
      hit.distance_m = c.distance_m;
      return hit;
    }
    hit.contact = *check(sample.q, carry, clearance_m_);
    return hit;
  }
  return std::nullopt;
}

std::optional<PathContact> SceneCheck::check_sequence(const MotionSequence& planned,
                                                      const SequenceCarries& carries) {
  bool holding = false;
  // The cylinder stands on a board when the gripper closes; the first motion after the close
  // (the lift) takes it off its support, so the held cylinder is checked from the next one on.
  bool lifted = false;
  for (int s = 0; s < planned.size(); ++s) {
    const auto& step = planned.step(s);
    if (step.kind == MotionSequence::StepKind::gripper) {
      if (step.gripper == motion::GripperAction::close) {
        holding = true;
        lifted = false;
      } else if (step.gripper == motion::GripperAction::open) {
        holding = false;
      }
      continue;
    }
    if (step.kind == MotionSequence::StepKind::wait) {
      continue;
    }
    const bool lifting = holding && !lifted;
    const Carry& carry = !holding ? carries.open : lifting ? carries.lifting : carries.holding;
    if (auto hit = check_path(step.trajectory, carry)) {
      hit->step = s;
      hit->phase = step.phase;
      return hit;
    }
    if (lifting) {
      lifted = true;
    }
  }
  return std::nullopt;
}

Carry carry_at_opening(const config::RobotConfig& robot, double opening_m) noexcept {
  Carry c;
  c.finger_q_m = 0.5 * (robot.gripper.gap_at_zero_m - opening_m);
  return c;
}

}  // namespace kr210::control
