#pragma once
/// One axis of a jerk-limited motion: a chain of constant-jerk segments (the "seven-phase
/// S-curve" and the shapes it collapses to), planned in closed form plus a bisection on the peak
/// velocity. Everything here is noexcept, allocation free and callable from any thread.

#include <array>
#include <cstdint>

namespace kr210::motion {

/// Limits of one axis (all > 0): velocity [unit/s], acceleration [unit/s^2], jerk [unit/s^3].
struct AxisLimits {
  double velocity = 0.0;
  double acceleration = 0.0;
  double jerk = 0.0;
};

/// Position, velocity, acceleration of one axis.
struct AxisState {
  double p = 0.0;
  double v = 0.0;
  double a = 0.0;
};

/// A piece of constant jerk: starts at t0_s in state `start`, lasts duration_s.
struct Segment {
  double t0_s = 0.0;
  double duration_s = 0.0;
  double jerk = 0.0;
  AxisState start{};
};

/// Constant-jerk segments back to back from t = 0; after the last one the axis rests at `end`.
/// Fixed capacity: copying allocates nothing.
class AxisProfile {
 public:
  static constexpr int kMaxSegments = 8;

  /// The axis resting at `position` (duration 0).
  void set_rest(double position) noexcept;
  /// Appends a piece; segments of zero duration are dropped.
  void push(double duration_s, double jerk) noexcept;
  /// Sets the end state to exactly `end` (removes the rounding of the integration).
  void finish(const AxisState& end) noexcept;

  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] int segment_count() const noexcept { return count_; }
  [[nodiscard]] const Segment& segment(int i) const noexcept { return segments_[i]; }
  [[nodiscard]] const AxisState& start() const noexcept { return start_; }
  [[nodiscard]] const AxisState& end() const noexcept { return end_; }

  /// State at t_s (clamped to [0, duration]); at and after the end exactly end().
  [[nodiscard]] AxisState sample(double t_s) const noexcept;
  /// Jerk at t_s (0 outside the segments).
  [[nodiscard]] double jerk_at(double t_s) const noexcept;
  /// Smallest and largest position over the whole profile (checked where v = 0).
  void position_range(double& min_p, double& max_p) const noexcept;

  void reset(const AxisState& start) noexcept;

 private:
  std::array<Segment, kMaxSegments> segments_{};
  int count_ = 0;
  double duration_s_ = 0.0;
  AxisState start_{};
  AxisState end_{};
  AxisState cursor_{};  ///< state at the end of the segments pushed so far
};

/// Integrates a constant-jerk piece.
[[nodiscard]] AxisState integrate(const AxisState& s, double jerk, double t_s) noexcept;

enum class ScurveStatus : std::uint8_t { ok, invalid_input, infeasible };

/// Time-optimal brake of one axis from `start` to v = 0, a = 0 (position free).
[[nodiscard]] ScurveStatus plan_axis_stop(const AxisLimits& limits, const AxisState& start,
                                          AxisProfile& out) noexcept;

/// Fastest move of one axis from `start` to rest at `target`: accelerate to a peak velocity,
/// cruise, decelerate to rest. From rest (or any state with zero acceleration) this is the
/// time-optimal jerk-limited motion; from a state with non-zero acceleration it is the fastest of
/// that family, which can be slightly slower than the true optimum.
[[nodiscard]] ScurveStatus plan_axis_fastest(const AxisLimits& limits, const AxisState& start,
                                             double target, AxisProfile& out) noexcept;

/// The same move stretched to last `duration_s` (>= the fastest duration) by lowering the peak
/// velocity and cruising longer. Returns infeasible when no profile of that family lasts exactly
/// duration_s: only when the axis must brake exactly onto the target (the PTP then lets that
/// axis arrive first and rest).
[[nodiscard]] ScurveStatus plan_axis_timed(const AxisLimits& limits, const AxisState& start,
                                           double target, double duration_s,
                                           AxisProfile& out) noexcept;

/// Shortest duration >= `at_least_s` that plan_axis_timed can achieve (the duration sets of moves
/// that start with a velocity can have gaps). Returns a negative value if none is found.
[[nodiscard]] double axis_next_feasible_duration(const AxisLimits& limits, const AxisState& start,
                                                 double target, double at_least_s) noexcept;

}  // namespace kr210::motion
