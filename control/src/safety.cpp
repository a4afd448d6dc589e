#include "kr210/control/safety.hpp"

#include <cmath>

namespace kr210::control {

const char* to_string(FaultReason reason) noexcept {
  switch (reason) {
    case FaultReason::none:
      return "none";
    case FaultReason::command_not_finite:
      return "command_not_finite";
    case FaultReason::command_position_limit:
      return "command_position_limit";
    case FaultReason::command_velocity_limit:
      return "command_velocity_limit";
    case FaultReason::command_acceleration_limit:
      return "command_acceleration_limit";
    case FaultReason::command_stop_distance:
      return "command_stop_distance";
    case FaultReason::state_not_finite:
      return "state_not_finite";
    case FaultReason::state_position_limit:
      return "state_position_limit";
    case FaultReason::feedback_stale:
      return "feedback_stale";
    case FaultReason::following_error:
      return "following_error";
    case FaultReason::drive_fault:
      return "drive_fault";
    case FaultReason::backend_read_error:
      return "backend_read_error";
    case FaultReason::backend_write_error:
      return "backend_write_error";
    case FaultReason::overrun:
      return "overrun";
    case FaultReason::collision:
      return "collision";
    case FaultReason::stream_timeout:
      return "stream_timeout";
  }
  return "unknown";
}

SafetySupervisor::SafetySupervisor(const kinematics::JointLimits& limits,
                                   const config::SafetyConfig& config, double period_s) noexcept
    : limits_(limits), config_(config), period_s_(period_s) {}

Violation SafetySupervisor::check_state(const hal::JointState& state,
                                        const JointVector& last_command,
                                        hal::Duration time) const noexcept {
  for (int j = 0; j < kNumJoints; ++j) {
    if (!std::isfinite(state.position_rad[j]) || !std::isfinite(state.velocity_rad_s[j])) {
      return {FaultReason::state_not_finite, j, state.position_rad[j], 0.0};
    }
  }
  for (int j = 0; j < kNumJoints; ++j) {
    if (state.drive[static_cast<std::size_t>(j)] == hal::DriveStatus::fault) {
      return {FaultReason::drive_fault, j, 0.0, 0.0};
    }
  }
  const double age_s = std::chrono::duration<double>(time - state.stamp).count();
  const double timeout_s = config_.feedback_timeout_cycles * period_s_;
  if (age_s > timeout_s + 1e-9) {
    return {FaultReason::feedback_stale, -1, age_s, timeout_s};
  }
  const double margin = config_.position_margin_rad;
  for (int j = 0; j < kNumJoints; ++j) {
    const double q = state.position_rad[j];
    if (q < limits_.lower_rad[j] - margin) {
      return {FaultReason::state_position_limit, j, q, limits_.lower_rad[j]};
    }
    if (q > limits_.upper_rad[j] + margin) {
      return {FaultReason::state_position_limit, j, q, limits_.upper_rad[j]};
    }
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const double error = std::abs(state.position_rad[j] - last_command[j]);
    if (error > config_.following_error_rad) {
      return {FaultReason::following_error, j, error, config_.following_error_rad};
    }
  }
  return {};
}

Violation SafetySupervisor::check_command(const JointState& command, const JointState& previous,
                                          double dt_s) const noexcept {
  for (int j = 0; j < kNumJoints; ++j) {
    if (!std::isfinite(command.q[j]) || !std::isfinite(command.qd[j]) ||
        !std::isfinite(command.qdd[j])) {
      return {FaultReason::command_not_finite, j, command.q[j], 0.0};
    }
  }
  const double margin = config_.position_margin_rad;
  for (int j = 0; j < kNumJoints; ++j) {
    const double q = command.q[j];
    if (q < limits_.lower_rad[j] - margin) {
      return {FaultReason::command_position_limit, j, q, limits_.lower_rad[j]};
    }
    if (q > limits_.upper_rad[j] + margin) {
      return {FaultReason::command_position_limit, j, q, limits_.upper_rad[j]};
    }
  }
  const bool have_dt = dt_s > 0.0;
  for (int j = 0; j < kNumJoints; ++j) {
    const double v_max = config_.velocity_factor * limits_.velocity_rad_s[j];
    const double v_diff = have_dt ? (command.q[j] - previous.q[j]) / dt_s : 0.0;
    if (std::abs(command.qd[j]) > v_max) {
      return {FaultReason::command_velocity_limit, j, command.qd[j], v_max};
    }
    if (std::abs(v_diff) > v_max) {
      return {FaultReason::command_velocity_limit, j, v_diff, v_max};
    }
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const double a_max = config_.acceleration_factor * limits_.acceleration_rad_s2[j];
    const double a_diff = have_dt ? (command.qd[j] - previous.qd[j]) / dt_s : 0.0;
    if (std::abs(command.qdd[j]) > a_max) {
      return {FaultReason::command_acceleration_limit, j, command.qdd[j], a_max};
    }
    if (std::abs(a_diff) > a_max) {
      return {FaultReason::command_acceleration_limit, j, a_diff, a_max};
    }
  }
  // A command is only safe if the arm can still stop from it inside the limits: braking harder
  // than the jerk-limited stop is impossible, so look one stop ahead (only while moving).
  if (command.qd.cwiseAbs().maxCoeff() > 0.0 || command.qdd.cwiseAbs().maxCoeff() > 0.0) {
    Trajectory stop;
    const PlanStatus status = plan_stop(limits_, command, stop);
    if (status == PlanStatus::out_of_limits) {
      const JointVector& end = stop.end_state().q;
      for (int j = 0; j < kNumJoints; ++j) {
        if (end[j] > limits_.upper_rad[j] + margin) {
          return {FaultReason::command_stop_distance, j, end[j], limits_.upper_rad[j]};
        }
        if (end[j] < limits_.lower_rad[j] - margin) {
          return {FaultReason::command_stop_distance, j, end[j], limits_.lower_rad[j]};
        }
      }
      return {FaultReason::command_stop_distance, -1, 0.0, 0.0};
    }
  }
  return {};
}

}  // namespace kr210::control
