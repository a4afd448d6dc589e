#pragma once
/// The safety supervisor: every measured state is checked after hw.read and every command before
/// hw.write. A check returns the first violation found (reason, joint, value, limit); the
/// controller latches it as a fault, plans the stop and refuses motion until acknowledged.
///
/// Control thread only: every check is noexcept and allocation free.

#include "kr210/config/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/hal/hardware.hpp"

#include <cstdint>

namespace kr210::control {

enum class FaultReason : std::uint8_t {
  none = 0,
  command_not_finite,
  command_position_limit,
  command_velocity_limit,
  command_acceleration_limit,
  command_stop_distance,  ///< braking from the command would end beyond a position limit
  state_not_finite,
  state_position_limit,
  feedback_stale,
  following_error,
  drive_fault,  ///< the backend reports a drive in fault
  backend_read_error,
  backend_write_error,
  overrun,    ///< too many consecutive overruns
  collision,  ///< the backend detected a collision (hal::CollisionReport: part and obstacle)
  /// A cycle hook driving the arm from an outside stream (kr210::streaming) got no new target
  /// for its configured number of cycles (value = cycles without a target, limit = the bound).
  stream_timeout,
};

/// Lower-case name ("following_error").
[[nodiscard]] const char* to_string(FaultReason reason) noexcept;

/// True where the backend itself is in fault: the arm holds position instead of being driven
/// through a stop trajectory.
[[nodiscard]] constexpr bool is_backend_fault(FaultReason reason) noexcept {
  return reason == FaultReason::backend_read_error || reason == FaultReason::backend_write_error ||
         reason == FaultReason::drive_fault;
}

struct Violation {
  FaultReason reason = FaultReason::none;
  int joint = -1;      ///< 0-based, -1 when not joint specific
  double value = 0.0;  ///< what was found (rad, rad/s, rad/s^2, s)
  double limit = 0.0;  ///< the bound it broke
  [[nodiscard]] bool ok() const noexcept { return reason == FaultReason::none; }
};

class SafetySupervisor {
 public:
  SafetySupervisor(const kinematics::JointLimits& limits, const config::SafetyConfig& config,
                   double period_s) noexcept;

  /// The measured state at loop time `time`: finite, within the position limits (with margin),
  /// fresh (stamp no older than feedback_timeout_cycles periods), no drive in fault, and within
  /// following_error_rad of `last_command` (the position written in the previous cycle).
  [[nodiscard]] Violation check_state(const hal::JointState& state, const JointVector& last_command,
                                      hal::Duration time) const noexcept;

  /// The command about to be written, `dt_s` after `previous`: finite; within the position
  /// limits; velocity (set-point and finite difference) within velocity_factor * limit;
  /// acceleration (set-point and finite difference) within acceleration_factor * limit; and a
  /// jerk-limited stop from it ends within the position limits.
  [[nodiscard]] Violation check_command(const JointState& command, const JointState& previous,
                                        double dt_s) const noexcept;

  [[nodiscard]] const kinematics::JointLimits& limits() const noexcept { return limits_; }

 private:
  kinematics::JointLimits limits_;
  config::SafetyConfig config_;
  double period_s_;
};

}  // namespace kr210::control
