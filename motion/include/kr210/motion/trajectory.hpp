#pragma once
/// Joint-space trajectories: jerk-limited synchronised PTP, jerk-limited stop, and the sampled
/// table of a LIN move. Planning PTP and stop and sampling any trajectory are noexcept and
/// allocation free, so they may run on the real-time control thread.

#include "kr210/kinematics/model.hpp"
#include "kr210/motion/scurve.hpp"

#include <cstdint>
#include <vector>

namespace kr210::motion {

using kinematics::JointLimits;
using kinematics::JointVector;
using kinematics::kNumJoints;
using kinematics::Pose;
using kinematics::RobotModel;

/// Joint position [rad], velocity [rad/s], acceleration [rad/s^2] and jerk [rad/s^3] (the jerk
/// is filled by Trajectory::sample; elsewhere it may stay zero).
struct JointState {
  JointVector q = JointVector::Zero();
  JointVector qd = JointVector::Zero();
  JointVector qdd = JointVector::Zero();
  JointVector qddd = JointVector::Zero();
};

enum class PlanStatus : std::uint8_t {
  ok,
  invalid_input,  ///< NaN, speed outside (0, 1], limits not positive, target outside limits
  out_of_limits,  ///< the motion would leave a joint's position (or velocity) limit
  unreachable,    ///< a Cartesian target or path point has no IK solution
  singular,       ///< the path passes (too near) a singularity
  joint_jump,     ///< consecutive path samples need a jump in a joint (IK branch change)
  infeasible,     ///< no profile satisfies the limits (should not happen for valid input)
};

/// Lower-case name ("out_of_limits"); "unknown" outside the enum.
[[nodiscard]] const char* to_string(PlanStatus status) noexcept;

/// A planned joint-space motion, sampled by time since its start.
///
/// Holds either six constant-jerk axis profiles (PTP, stop: fixed size, copy and assignment
/// allocate nothing) or a LIN table (q, qd, qdd at a fixed period, computed at plan time and
/// interpolated when sampled; copying such a trajectory allocates, sampling does not).
/// A default-constructed Trajectory rests at q = 0 with duration 0.
class Trajectory {
 public:
  enum class Kind : std::uint8_t { rest, profile, table };

  Trajectory() = default;
  Trajectory(const Trajectory&) = default;
  Trajectory& operator=(const Trajectory&) = default;
  Trajectory(Trajectory&&) noexcept = default;
  Trajectory& operator=(Trajectory&&) noexcept = default;
  ~Trajectory() = default;

  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  /// State at t_s, clamped to [0, duration], jerk included (LIN tables: the slope of their
  /// linear acceleration); at and after the end exactly end_state() with zero jerk.
  /// noexcept, allocation free, any thread.
  void sample(double t_s, JointState& out) const noexcept;
  [[nodiscard]] const JointState& end_state() const noexcept { return end_; }
  [[nodiscard]] const JointState& start_state() const noexcept { return start_; }
  [[nodiscard]] Kind kind() const noexcept { return kind_; }

  /// Axis profiles (kind() == profile): for tests and the CLI (switching times, jerk per piece).
  [[nodiscard]] const AxisProfile& axis(int joint) const noexcept { return axes_[joint]; }
  /// LIN table (kind() == table): period [s] and the samples, first at t = 0, last at the end.
  [[nodiscard]] double table_period_s() const noexcept { return table_period_s_; }
  [[nodiscard]] const std::vector<JointState>& table() const noexcept { return table_; }

  /// Rest at `q` (duration 0). Allocation free (keeps any table capacity).
  void set_rest(const JointVector& q) noexcept;
  /// Takes six finished axis profiles; duration = the longest. Allocation free.
  void set_profiles(const std::array<AxisProfile, kNumJoints>& axes) noexcept;
  /// Ends the trajectory at t_s (0 < t_s < duration): the end state becomes the (moving) state
  /// there, sampling at and after t_s returns it. Used to hand a motion over to the next one
  /// before it stops (approximate positioning). Outside (0, duration) nothing changes.
  /// Allocation free.
  void truncate(double t_s) noexcept;
  /// Takes a LIN table (>= 1 sample at period_s; the last sample is the end state, at rest).
  void set_table(std::vector<JointState> samples, double period_s);

 private:
  Kind kind_ = Kind::rest;
  double duration_s_ = 0.0;
  JointState start_{};
  JointState end_{};
  std::array<AxisProfile, kNumJoints> axes_{};
  double table_period_s_ = 0.0;
  std::vector<JointState> table_;
};

/// Options of a PTP beyond the limits.
struct PtpOptions {
  /// In (0, 1]: scales velocity, acceleration and jerk limits by s, s^2, s^3 (the same path,
  /// time-scaled by 1/s).
  double speed_fraction = 1.0;
  /// The move lasts at least this long [s] (every axis is stretched to it); 0: as fast as allowed.
  double min_duration_s = 0.0;
};

/// Why plan_ptp refused: the joint (0-based; -1 when no single joint is at fault) and a static
/// sentence (never freed, no allocation).
struct PtpRefusal {
  int joint = -1;
  const char* reason = "";
};

/// Synchronised jerk-limited PTP from `start` (any velocity and acceleration within the limits)
/// to rest at `target`. Each axis takes its time-optimal profile within its position limits; the
/// others are replanned to arrive at the same instant, within every limit. speed_fraction in
/// (0, 1] scales velocity, acceleration and jerk limits by s, s^2, s^3 (the same path,
/// time-scaled by 1/s).
/// Returns invalid_input for NaN, a target or start position outside the position limits, a start
/// velocity/acceleration beyond the (unscaled) limits or one that must overshoot the velocity
/// limit, or a speed outside (0, 1]; out_of_limits if every profile to the target leaves a
/// position limit (judged on the profile, not on a worst-case stop). `out` is only written on ok.
/// noexcept, allocation free, any thread.
[[nodiscard]] PlanStatus plan_ptp(const JointLimits& limits, const JointState& start,
                                  const JointVector& target, double speed_fraction,
                                  Trajectory& out) noexcept;
/// The same with options (minimum duration) and, if `refusal` is given, the joint and the reason
/// of a refusal.
[[nodiscard]] PlanStatus plan_ptp(const JointLimits& limits, const JointState& start,
                                  const JointVector& target, const PtpOptions& options,
                                  Trajectory& out, PtpRefusal* refusal = nullptr) noexcept;

/// Jerk-limited stop to rest in the shortest time the (unscaled) limits allow: each axis brakes
/// time-optimally on its own (not synchronised) and then holds. Works from any state, also one
/// beyond the limits (an acceleration above the limit is first ramped down at the jerk limit).
/// Position limits are not a constraint of the stop (braking harder is impossible): if the stop
/// ends beyond a position limit it is still written to `out` and out_of_limits is returned, so the
/// caller can execute it anyway and raise a fault. invalid_input (NaN, non-positive limits) leaves
/// `out` unchanged. noexcept, allocation free, real-time thread.
[[nodiscard]] PlanStatus plan_stop(const JointLimits& limits, const JointState& start,
                                   Trajectory& out) noexcept;

}  // namespace kr210::motion
