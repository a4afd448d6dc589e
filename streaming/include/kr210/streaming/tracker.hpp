#pragma once
/// Online jerk-limited tracking of a moving joint reference, replanned every cycle.
///
/// Each cycle the tracker plans, per axis, the time-optimal jerk-limited motion (kr210::motion's
/// plan_axis_fastest) that brings the tracking error e = state - reference to rest at zero, in
/// the frame that moves with the reference velocity r_v (the reference is taken to keep that
/// velocity over the horizon). The error's velocity bound is v_max - |r_v|, so the absolute
/// velocity r_v + e_v stays within v_max; acceleration and jerk are the axis limits. The faster
/// axes are stretched to the slowest one's duration (plan_axis_timed) so that a large correction
/// moves the joints in step, as a PTP does. The command is the plan sampled one period ahead; the
/// next cycle plans again from there, so a new target simply starts a new plan from the current
/// (p, v, a): position, velocity and acceleration stay continuous, jerk stays within the limits.
///
/// Why not a full plan_ptp per cycle: plan_ptp plans to rest at the target, so a moving target
/// would be tracked with a lag of about its braking distance; the error frame removes that lag
/// for a target moving at constant velocity and costs the same per-axis solves (see
/// tools/benchmarks/streaming_bench.cpp).
///
/// An error state outside the reduced bounds (the reference velocity jumped) first brakes the
/// error velocity to zero (plan_axis_stop in the error frame: the absolute velocity moves
/// monotonically towards r_v) and then plans the position.
///
/// Control thread: every member is noexcept and allocation free.

#include "kr210/kinematics/model.hpp"
#include "kr210/motion/trajectory.hpp"

namespace kr210::streaming {

using kinematics::JointVector;
using kinematics::kNumJoints;

class Tracker {
 public:
  Tracker() = default;
  /// Limits scaled by speed_fraction (0, 1]: velocity s, acceleration s^2, jerk s^3.
  void set_limits(const kinematics::JointLimits& limits, double speed_fraction) noexcept;
  /// Starts from this command state (velocity and acceleration included).
  void reset(const motion::JointState& state) noexcept;

  /// One cycle: the command `period_s` ahead, tracking a reference at `reference_q` [rad] now,
  /// moving at `reference_qd` [rad/s] (clamped to 95 % of the velocity limit).
  [[nodiscard]] const motion::JointState& step(const JointVector& reference_q,
                                               const JointVector& reference_qd,
                                               double period_s) noexcept;

  [[nodiscard]] const motion::JointState& state() const noexcept { return state_; }
  /// Time the last plan needed to reach the reference [s] (0: on it).
  [[nodiscard]] double time_to_target_s() const noexcept { return time_to_target_s_; }

 private:
  motion::AxisLimits axis_[kNumJoints]{};
  motion::JointState state_{};
  double time_to_target_s_ = 0.0;
};

}  // namespace kr210::streaming
