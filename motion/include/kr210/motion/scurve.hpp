#pragma once
/// One axis of a jerk-limited motion: a chain of constant-jerk segments (the "seven-phase
/// S-curve" and the shapes it collapses to), planned in closed form plus a root search on the peak
/// velocity. Everything here is noexcept, allocation free and callable from any thread.

#include <array>
#include <cstdint>
#include <limits>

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
/// Fixed capacity: copying allocates nothing. The planners here need at most 9 segments (a
/// lead piece and a stop of three where the acceleration keeps its sign; else a
/// hardest brake of two pieces where nothing else stays within the position range; then jerk,
/// hold, jerk to the peak velocity; cruise; jerk, hold, jerk to rest).
class AxisProfile {
 public:
  static constexpr int kMaxSegments = 10;

  /// The axis resting at `position` (duration 0).
  void set_rest(double position) noexcept;
  /// Appends a piece; segments of zero duration are skipped (true). False, and nothing appended,
  /// when the profile already holds kMaxSegments: the caller must treat the profile as invalid.
  bool push(double duration_s, double jerk) noexcept;
  /// Sets the end state to exactly `end` (removes the rounding of the integration).
  void finish(const AxisState& end) noexcept;

  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] int segment_count() const noexcept { return count_; }
  [[nodiscard]] const Segment& segment(int i) const noexcept { return segments_[i]; }
  [[nodiscard]] const AxisState& start() const noexcept { return start_; }
  [[nodiscard]] const AxisState& end() const noexcept { return end_; }

  /// State at t_s (clamped to [0, duration]); at and after the end exactly end().
  [[nodiscard]] AxisState sample(double t_s) const noexcept;
  /// The same, and the jerk of the piece at t_s (0 at and after the end).
  [[nodiscard]] AxisState sample(double t_s, double& jerk) const noexcept;
  /// Jerk at t_s (0 outside the segments). sample() gives position, velocity, acceleration.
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
[[nodiscard]] inline AxisState integrate(const AxisState& s, double jerk, double t_s) noexcept {
  const double t = t_s;
  return {s.p + t * (s.v + t * (0.5 * s.a + t * (jerk / 6.0))), s.v + t * (s.a + t * 0.5 * jerk),
          s.a + t * jerk};
}

// Sampling runs on the control cycle for every axis: inline, so that a trajectory's sample()
// needs no call per axis.
inline AxisState AxisProfile::sample(double t_s, double& jerk) const noexcept {
  jerk = 0.0;
  if (!(t_s < duration_s_)) {
    return end_;
  }
  if (!(t_s > 0.0)) {
    if (count_ > 0) {
      jerk = segments_[0].jerk;
    }
    return start_;
  }
  int i = count_ - 1;
  while (i > 0 && segments_[i].t0_s > t_s) {
    --i;
  }
  const Segment& s = segments_[i];
  jerk = s.jerk;
  return integrate(s.start, s.jerk, t_s - s.t0_s);
}

/// Position bounds a profile must stay within [position unit]; unbounded by default.
struct AxisRange {
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
};

enum class ScurveStatus : std::uint8_t {
  ok,
  invalid_input,
  infeasible,
  out_of_range,  ///< every profile of the family to the target leaves the AxisRange
};

/// Time-optimal brake of one axis from `start` to v = 0, a = 0 (position free).
[[nodiscard]] ScurveStatus plan_axis_stop(const AxisLimits& limits, const AxisState& start,
                                          AxisProfile& out) noexcept;

/// Time-optimal move of one axis from `start` (|v| <= v_max, |a| <= a_max, and the velocity at
/// which the acceleration runs out, v + a|a|/2j, within v_max) to rest at `target`: the fastest
/// of every "velocity change to a peak vp, cruise at vp, velocity change to rest" profile, i.e.
/// the cruise at +-v_max where it fits and every no-cruise root in vp (a moving start can have
/// several; the fastest is taken, not the first), and of the profiles in which the acceleration
/// of a braking start keeps its sign to the end (no zero-acceleration point, so no peak vp).
/// tests/motion/scurve_optimal_test.cpp holds it to independent optima, one of them a scan of
/// the bang-bang switching times.
[[nodiscard]] ScurveStatus plan_axis_fastest(const AxisLimits& limits, const AxisState& start,
                                             double target, AxisProfile& out) noexcept;
/// The same, fastest among the profiles that stay within `range` (a reversing move brakes at
/// the limits and so needs less room than a stop); out_of_range when none does.
[[nodiscard]] ScurveStatus plan_axis_fastest(const AxisLimits& limits, const AxisState& start,
                                             double target, const AxisRange& range,
                                             AxisProfile& out) noexcept;

/// One axis's fastest move and what it was built from, so that it can be stretched later
/// (plan_axis_timed, axis_next_feasible_duration) without searching again. Fixed size, copying
/// allocates nothing.
struct AxisMove {
  AxisLimits limits{};
  AxisState start{};
  double target = 0.0;
  AxisRange range{};
  AxisProfile fastest{};  ///< the fastest profile within `range`
  /// > 0 when no profile of the family stays within the range: the move first brakes as hard as
  /// the limits allow (brake_s long) to v = 0 at `resume`, then takes the family from there.
  double brake_s = 0.0;
  AxisState resume{};
  double peak_velocity = 0.0;  ///< vp of the family part of `fastest`
};

/// plan_axis_fastest within `range`, keeping what stretching needs. A moving start for which no
/// velocity-change / cruise / velocity-change profile stays inside brakes as hard as the limits
/// allow first; out_of_range only when even that leaves the range (then no trajectory within
/// the limits stays inside) or nothing from there reaches the target inside it.
[[nodiscard]] ScurveStatus plan_axis_move(const AxisLimits& limits, const AxisState& start,
                                          double target, const AxisRange& range,
                                          AxisMove& out) noexcept;

/// `move` stretched to last `duration_s` (>= its fastest duration), within its range: the family
/// with a lower peak velocity, or where that has a gap (a braking start near its target) a brake
/// hard-then-held or held-then-hard at a lower deceleration; infeasible when none lasts exactly
/// that long inside it (see axis_next_feasible_duration), and `out` is then `move.fastest`.
[[nodiscard]] ScurveStatus plan_axis_timed(const AxisMove& move, double duration_s,
                                           AxisProfile& out) noexcept;

/// Shortest duration >= `at_least_s` to which `move` can be stretched (a move that must brake
/// exactly onto its target has a gap above its fastest duration); negative if none is found.
[[nodiscard]] double axis_next_feasible_duration(const AxisMove& move, double at_least_s) noexcept;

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
