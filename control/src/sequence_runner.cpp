// Runs a planned motion sequence per cycle (real time).
#include "kr210/control/sequence.hpp"

namespace kr210::control {

namespace {

bool is_ptp(MotionSequence::StepKind kind) noexcept {
  return kind == MotionSequence::StepKind::ptp || kind == MotionSequence::StepKind::ptp_to_pose;
}

/// The HAL's command for a sequence step's gripper action (same three values).
hal::GripperAction to_hal(motion::GripperAction action) noexcept {
  switch (action) {
    case motion::GripperAction::open:
      return hal::GripperAction::open;
    case motion::GripperAction::close:
      return hal::GripperAction::close;
    case motion::GripperAction::hold:
      break;
  }
  return hal::GripperAction::hold;
}

}  // namespace

const char* to_string(RunnerStatus status) noexcept {
  switch (status) {
    case RunnerStatus::idle:
      return "idle";
    case RunnerStatus::running:
      return "running";
    case RunnerStatus::step_finished:
      return "step_finished";
    case RunnerStatus::done:
      return "done";
    case RunnerStatus::failed:
      return "failed";
  }
  return "unknown";
}

const char* to_string(RunnerFailure failure) noexcept {
  switch (failure) {
    case RunnerFailure::none:
      return "none";
    case RunnerFailure::not_planned:
      return "not_planned";
    case RunnerFailure::gripper_timeout:
      return "gripper_timeout";
    case RunnerFailure::grasp_missed:
      return "grasp_missed";
    case RunnerFailure::object_lost:
      return "object_lost";
  }
  return "unknown";
}

void SequenceRunner::start(const MotionSequence& planned, double t_s) noexcept {
  sequence_ = &planned;
  step_ = 0;
  carrying_ = false;
  last_action_ = hal::GripperAction::hold;
  failure_ = RunnerFailure::none;
  hold_.q = planned.start_q();
  hold_.qd.setZero();
  hold_.qdd.setZero();
  if (!planned.planned()) {
    status_ = RunnerStatus::failed;
    failure_ = RunnerFailure::not_planned;
    return;
  }
  status_ = planned.size() == 0 ? RunnerStatus::done : RunnerStatus::running;
  begin_step(t_s);
}

void SequenceRunner::begin_step(double t_s) noexcept {
  step_start_s_ = t_s;
  elapsed_s_ = 0.0;
  gripper_seen_busy_ = false;
}

Phase SequenceRunner::current_phase() const noexcept {
  switch (status_) {
    case RunnerStatus::idle:
      return Phase::idle;
    case RunnerStatus::done:
      return Phase::done;
    case RunnerStatus::failed:
      return Phase::failed;
    case RunnerStatus::running:
    case RunnerStatus::step_finished:
      break;
  }
  return sequence_->step(step_).phase;
}

RunnerStatus SequenceRunner::update(double t_s, const hal::GripperState& gripper,
                                    JointState& setpoint,
                                    hal::GripperCommand& gripper_command) noexcept {
  if (status_ == RunnerStatus::idle) {
    return status_;  // never started: nothing to command
  }
  gripper_command.action = last_action_;
  if (status_ != RunnerStatus::running && status_ != RunnerStatus::step_finished) {
    setpoint = hold_;
    return status_;
  }
  using StepKind = MotionSequence::StepKind;
  const MotionSequence::Step& st = sequence_->step(step_);
  elapsed_s_ = t_s - step_start_s_;
  auto fail = [&](RunnerFailure why) {
    failure_ = why;
    status_ = RunnerStatus::failed;
    hold_.qd.setZero();
    hold_.qdd.setZero();
    setpoint = hold_;
    return status_;
  };
  const bool opening = st.kind == StepKind::gripper && st.gripper == motion::GripperAction::open;
  if (carrying_ && !gripper.holding && !opening) {
    return fail(RunnerFailure::object_lost);
  }
  bool finished = false;
  double finished_at = t_s;
  switch (st.kind) {
    case StepKind::ptp:
    case StepKind::ptp_to_pose:
    case StepKind::lin:
      st.trajectory.sample(elapsed_s_, setpoint);
      hold_ = setpoint;
      finished = elapsed_s_ >= st.trajectory.duration_s();
      finished_at = step_start_s_ + st.trajectory.duration_s();
      break;
    case StepKind::wait:
      setpoint = hold_;
      finished = elapsed_s_ >= st.wait_s;
      finished_at = step_start_s_ + st.wait_s;
      break;
    case StepKind::gripper:
      setpoint = hold_;
      last_action_ = to_hal(st.gripper);
      gripper_command.action = last_action_;
      // The state read this cycle may still describe the previous action: only a done that
      // follows a not-done belongs to this command.
      if (!gripper.done) {
        gripper_seen_busy_ = true;
      } else if (gripper_seen_busy_) {
        finished = true;
        if (st.gripper == motion::GripperAction::close) {
          if (!gripper.holding) {
            return fail(RunnerFailure::grasp_missed);
          }
          carrying_ = true;
        } else {
          carrying_ = false;
        }
      }
      if (!finished && elapsed_s_ > gripper_timeout_s) {
        return fail(RunnerFailure::gripper_timeout);
      }
      break;
  }
  if (!finished) {
    status_ = RunnerStatus::running;
    return status_;
  }
  ++step_;
  if (step_ >= sequence_->size()) {
    step_ = sequence_->size() - 1;
    status_ = RunnerStatus::done;
    return status_;
  }
  begin_step(finished_at);
  // The next motion step already runs for the rest of this cycle: its setpoint belongs to t_s, not
  // the previous step's end (which lies up to one cycle back). After a blended PTP the robot is
  // moving at the handover, so holding that end state for a cycle would lag and then jump.
  const MotionSequence::Step& next = sequence_->step(step_);
  if (is_ptp(next.kind) || next.kind == StepKind::lin) {
    elapsed_s_ = t_s - step_start_s_;
    next.trajectory.sample(elapsed_s_, setpoint);
    hold_ = setpoint;
  }
  status_ = RunnerStatus::step_finished;
  return status_;
}

}  // namespace kr210::control
