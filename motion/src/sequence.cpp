// Motion sequences: plan every step up front (set-up thread).
#include "kr210/motion/sequence.hpp"

#include "kr210/kinematics/kinematics.hpp"

#include <cmath>
#include <cstdio>

namespace kr210::motion {

namespace {

std::string format(const char* fmt, double a = 0.0, double b = 0.0, double c = 0.0, double d = 0.0,
                   double e = 0.0) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, fmt, a, b, c, d, e);
  return buffer;
}

/// Why plan_ptp refused, in words a user can act on.
std::string ptp_reason(const JointLimits& l, const JointVector& target, PlanStatus status) {
  for (int i = 0; i < kNumJoints; ++i) {
    if (!std::isfinite(target[i])) {
      return format("PTP target joint %.0f is not a number", i + 1.0);
    }
    if (target[i] < l.lower_rad[i] || target[i] > l.upper_rad[i]) {
      return format("PTP target joint %.0f = %.4f rad is outside its limits [%.4f, %.4f]", i + 1.0,
                    target[i], l.lower_rad[i], l.upper_rad[i]);
    }
  }
  return std::string("PTP refused: ") + to_string(status);
}

bool is_ptp(MotionSequence::StepKind kind) noexcept {
  return kind == MotionSequence::StepKind::ptp || kind == MotionSequence::StepKind::ptp_to_pose;
}

}  // namespace

void MotionSequence::add_ptp(const JointVector& target, Phase phase, double blend_s) {
  Step s;
  s.kind = StepKind::ptp;
  s.phase = phase;
  s.joint_target = target;
  s.blend_s = blend_s;
  steps_.push_back(std::move(s));
  planned_ = false;
}

void MotionSequence::add_ptp_to_pose(const Pose& target, Phase phase, double blend_s) {
  Step s;
  s.kind = StepKind::ptp_to_pose;
  s.phase = phase;
  s.pose_target = target;
  s.blend_s = blend_s;
  steps_.push_back(std::move(s));
  planned_ = false;
}

void MotionSequence::add_lin(const Pose& target, Phase phase) {
  Step s;
  s.kind = StepKind::lin;
  s.phase = phase;
  s.pose_target = target;
  steps_.push_back(std::move(s));
  planned_ = false;
}

void MotionSequence::add_wait(double duration_s, Phase phase) {
  Step s;
  s.kind = StepKind::wait;
  s.phase = phase;
  s.wait_s = duration_s;
  steps_.push_back(std::move(s));
  planned_ = false;
}

void MotionSequence::add_gripper(GripperAction action, Phase phase) {
  Step s;
  s.kind = StepKind::gripper;
  s.phase = phase;
  s.gripper = action;
  steps_.push_back(std::move(s));
  planned_ = false;
}

void MotionSequence::clear() {
  steps_.clear();
  planned_ = false;
}

bool MotionSequence::try_blend_into(int index, const JointLimits& limits, double speed_fraction) {
  Step& prev = steps_[static_cast<std::size_t>(index - 1)];
  Step& next = steps_[static_cast<std::size_t>(index)];
  const double full = prev.trajectory.duration_s();
  if (!is_ptp(prev.kind) || prev.blend_s <= 0.0 || full <= 0.0) {
    return false;
  }
  const double handover = full - std::min(prev.blend_s, 0.5 * full);
  JointState from;
  prev.trajectory.sample(handover, from);
  Trajectory blended;
  if (plan_ptp(limits, from, next.joint_target, speed_fraction, blended) != PlanStatus::ok) {
    return false;  // e.g. the moving state cannot reach the target within the limits: stop exactly
  }
  prev.trajectory.truncate(handover);
  prev.blended = true;
  next.trajectory = blended;
  return true;
}

double MotionSequence::motion_duration_s() const noexcept {
  double total = 0.0;
  for (const Step& s : steps_) {
    total += s.kind == StepKind::wait ? s.wait_s : s.trajectory.duration_s();
  }
  return total;
}

SequencePlan MotionSequence::plan(const RobotModel& model, const JointVector& start_q,
                                  double speed_fraction, double period_s) {
  planned_ = false;
  start_q_ = start_q;
  JointVector q = start_q;
  int reduced = 0;
  auto fail = [&](int index, PlanStatus status, std::string reason) {
    SequencePlan p;
    p.status = status;
    p.failed_step = index;
    p.phase = steps_[static_cast<std::size_t>(index)].phase;
    p.reason = format("step %.0f (", index + 0.0) + phase_name(p.phase) + "): " + reason;
    return p;
  };
  for (int i = 0; i < size(); ++i) {
    Step& st = steps_[static_cast<std::size_t>(i)];
    switch (st.kind) {
      case StepKind::ptp_to_pose: {
        kinematics::IkResult ik;
        const Eigen::Vector3d x = st.pose_target.translation();
        if (!st.pose_target.matrix().allFinite() ||
            kinematics::inverse(model, st.pose_target, q, ik) != kinematics::IkStatus::ok ||
            ik.count == 0) {
          return fail(i, PlanStatus::unreachable,
                      format("pose (%.3f, %.3f, %.3f) m is out of reach", x.x(), x.y(), x.z()));
        }
        const std::optional<int> best = kinematics::select_nearest(model, ik, q);
        if (!best) {
          return fail(i, PlanStatus::out_of_limits,
                      format("pose (%.3f, %.3f, %.3f) m has no IK solution within the joint limits",
                             x.x(), x.y(), x.z()));
        }
        st.joint_target = ik.solutions[static_cast<std::size_t>(*best)].q;
        [[fallthrough]];
      }
      case StepKind::ptp: {
        if (!(st.blend_s >= 0.0 && std::isfinite(st.blend_s))) {
          return fail(i, PlanStatus::invalid_input,
                      format("blend of %.3f s is not a finite non-negative time", st.blend_s));
        }
        st.blended = false;
        if (i > 0 && try_blend_into(i, model.limits, speed_fraction)) {
          break;
        }
        JointState from;
        from.q = q;
        const PlanStatus status =
            plan_ptp(model.limits, from, st.joint_target, speed_fraction, st.trajectory);
        if (status != PlanStatus::ok) {
          return fail(i, status, ptp_reason(model.limits, st.joint_target, status));
        }
        break;
      }
      case StepKind::lin: {
        LinPlan lin = plan_lin(model, q, st.pose_target, speed_fraction, period_s);
        if (lin.status != PlanStatus::ok) {
          return fail(i, lin.status, "LIN refused: " + lin.reason);
        }
        reduced += lin.speed_reduced ? 1 : 0;
        st.trajectory = std::move(lin.trajectory);
        break;
      }
      case StepKind::wait:
        if (!(st.wait_s >= 0.0 && std::isfinite(st.wait_s))) {
          return fail(i, PlanStatus::invalid_input,
                      format("wait of %.3f s is not a finite non-negative time", st.wait_s));
        }
        st.trajectory.set_rest(q);
        break;
      case StepKind::gripper:
        if (st.gripper != GripperAction::open && st.gripper != GripperAction::close) {
          return fail(i, PlanStatus::invalid_input, "a gripper step must open or close");
        }
        st.trajectory.set_rest(q);
        break;
    }
    // The next step starts where this one ends; after a PTP that is its target (a blend into
    // the next PTP only shortens this trajectory, the next one is planned from the handover).
    q = is_ptp(st.kind) ? st.joint_target : st.trajectory.end_state().q;
  }
  end_q_ = q;
  planned_ = true;
  SequencePlan ok;
  ok.speed_reduced_steps = reduced;
  return ok;
}

}  // namespace kr210::motion
