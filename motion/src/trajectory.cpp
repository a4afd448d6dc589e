// Joint-space trajectories: six axis profiles (PTP, stop) or a LIN table, and their planners.
#include "kr210/motion/trajectory.hpp"

#include <algorithm>
#include <cmath>

namespace kr210::motion {

const char* to_string(PlanStatus status) noexcept {
  switch (status) {
    case PlanStatus::ok:
      return "ok";
    case PlanStatus::invalid_input:
      return "invalid_input";
    case PlanStatus::out_of_limits:
      return "out_of_limits";
    case PlanStatus::unreachable:
      return "unreachable";
    case PlanStatus::singular:
      return "singular";
    case PlanStatus::joint_jump:
      return "joint_jump";
    case PlanStatus::infeasible:
      return "infeasible";
  }
  return "unknown";
}

void Trajectory::set_rest(const JointVector& q) noexcept {
  kind_ = Kind::rest;
  duration_s_ = 0.0;
  start_.q = q;
  start_.qd.setZero();
  start_.qdd.setZero();
  end_ = start_;
  table_.clear();
  table_period_s_ = 0.0;
}

void Trajectory::set_profiles(const std::array<AxisProfile, kNumJoints>& axes) noexcept {
  kind_ = Kind::profile;
  axes_ = axes;
  duration_s_ = 0.0;
  for (int i = 0; i < kNumJoints; ++i) {
    const AxisProfile& a = axes_[i];
    duration_s_ = std::max(duration_s_, a.duration_s());
    start_.q[i] = a.start().p;
    start_.qd[i] = a.start().v;
    start_.qdd[i] = a.start().a;
    end_.q[i] = a.end().p;
    end_.qd[i] = a.end().v;
    end_.qdd[i] = a.end().a;
  }
  table_.clear();
  table_period_s_ = 0.0;
}

void Trajectory::set_table(std::vector<JointState> samples, double period_s) {
  if (samples.empty() || !(period_s > 0.0)) {
    set_rest(samples.empty() ? JointVector::Zero() : samples.front().q);
    return;
  }
  kind_ = Kind::table;
  table_ = std::move(samples);
  table_period_s_ = period_s;
  start_ = table_.front();
  end_ = table_.back();
  end_.qd.setZero();
  end_.qdd.setZero();
  table_.back() = end_;
  duration_s_ = period_s * static_cast<double>(table_.size() - 1);
}

void Trajectory::truncate(double t_s) noexcept {
  if (kind_ == Kind::rest || !(t_s > 0.0 && t_s < duration_s_)) {
    return;
  }
  JointState at;
  sample(t_s, at);
  end_ = at;
  duration_s_ = t_s;
}

void Trajectory::sample(double t_s, JointState& out) const noexcept {
  if (kind_ == Kind::rest || !(t_s < duration_s_)) {
    out = end_;
    out.qddd.setZero();
    return;
  }
  const double t = t_s > 0.0 ? t_s : 0.0;
  if (kind_ == Kind::profile) {
    for (int i = 0; i < kNumJoints; ++i) {
      double jerk = 0.0;
      const AxisState s = axes_[i].sample(t, jerk);
      out.q[i] = s.p;
      out.qd[i] = s.v;
      out.qdd[i] = s.a;
      out.qddd[i] = jerk;
    }
    return;
  }
  // Table: cubic Hermite on q with the stored qd as slopes, linear in qd and qdd.
  const double x = t / table_period_s_;
  const auto last = static_cast<double>(table_.size() - 1);
  const double k_f = std::min(std::floor(x), last - 1.0);
  const auto k = static_cast<std::size_t>(k_f);
  const double u = std::clamp(x - k_f, 0.0, 1.0);
  const JointState& a = table_[k];
  const JointState& b = table_[k + 1];
  const double h = table_period_s_;
  const double u2 = u * u;
  const double u3 = u2 * u;
  const double h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
  const double h10 = u3 - 2.0 * u2 + u;
  const double h01 = -2.0 * u3 + 3.0 * u2;
  const double h11 = u3 - u2;
  out.q = h00 * a.q + h10 * h * a.qd + h01 * b.q + h11 * h * b.qd;
  out.qd = (1.0 - u) * a.qd + u * b.qd;
  out.qdd = (1.0 - u) * a.qdd + u * b.qdd;
  out.qddd = (b.qdd - a.qdd) / h;  // the slope of the linear qdd
}

namespace {

bool finite(const JointVector& v) noexcept {
  return v.allFinite();
}

bool valid_limits(const JointLimits& l) noexcept {
  return finite(l.lower_rad) && finite(l.upper_rad) && finite(l.velocity_rad_s) &&
         finite(l.acceleration_rad_s2) && finite(l.jerk_rad_s3) &&
         (l.upper_rad.array() >= l.lower_rad.array()).all() &&
         (l.velocity_rad_s.array() > 0.0).all() && (l.acceleration_rad_s2.array() > 0.0).all() &&
         (l.jerk_rad_s3.array() > 0.0).all();
}

AxisLimits axis_limits(const JointLimits& l, int i, double s) noexcept {
  return {l.velocity_rad_s[i] * s, l.acceleration_rad_s2[i] * s * s, l.jerk_rad_s3[i] * s * s * s};
}

// Tolerance of the limit checks on the start state and of the position-range check: rounding of
// the caller's state, not a real excess.
constexpr double kRelTol = 1e-9;
constexpr double kPosTol = 1e-9;  // [rad]

bool within_position(const JointLimits& l, int i, const AxisProfile& p) noexcept {
  double lo = 0.0;
  double hi = 0.0;
  p.position_range(lo, hi);
  return lo >= l.lower_rad[i] - kPosTol && hi <= l.upper_rad[i] + kPosTol;
}

}  // namespace

PlanStatus plan_ptp(const JointLimits& limits, const JointState& start, const JointVector& target,
                    double speed_fraction, Trajectory& out) noexcept {
  PtpOptions options;
  options.speed_fraction = speed_fraction;
  return plan_ptp(limits, start, target, options, out, nullptr);
}

PlanStatus plan_ptp(const JointLimits& limits, const JointState& start, const JointVector& target,
                    const PtpOptions& options, Trajectory& out, PtpRefusal* refusal) noexcept {
  auto refuse = [&](PlanStatus status, int joint, const char* reason) {
    if (refusal != nullptr) {
      refusal->joint = joint;
      refusal->reason = reason;
    }
    return status;
  };
  const double speed_fraction = options.speed_fraction;
  if (!valid_limits(limits)) {
    return refuse(PlanStatus::invalid_input, -1, "the joint limits are not finite and positive");
  }
  if (!(speed_fraction > 0.0 && speed_fraction <= 1.0)) {
    return refuse(PlanStatus::invalid_input, -1, "the speed fraction is outside (0, 1]");
  }
  if (!(options.min_duration_s >= 0.0 && std::isfinite(options.min_duration_s))) {
    return refuse(PlanStatus::invalid_input, -1, "the minimum duration is not finite and >= 0");
  }
  for (int i = 0; i < kNumJoints; ++i) {
    if (!std::isfinite(start.q[i]) || !std::isfinite(start.qd[i]) || !std::isfinite(start.qdd[i])) {
      return refuse(PlanStatus::invalid_input, i, "the start state is not a number");
    }
    if (!std::isfinite(target[i])) {
      return refuse(PlanStatus::invalid_input, i, "the target is not a number");
    }
    if (target[i] < limits.lower_rad[i] || target[i] > limits.upper_rad[i]) {
      return refuse(PlanStatus::invalid_input, i, "the target is outside the position limits");
    }
    if (start.q[i] < limits.lower_rad[i] || start.q[i] > limits.upper_rad[i]) {
      return refuse(PlanStatus::invalid_input, i, "the start is outside the position limits");
    }
    const double v_lim = limits.velocity_rad_s[i] * (1.0 + kRelTol);
    const double a_lim = limits.acceleration_rad_s2[i] * (1.0 + kRelTol);
    if (std::fabs(start.qd[i]) > v_lim) {
      return refuse(PlanStatus::invalid_input, i, "the start velocity is beyond its limit");
    }
    if (std::fabs(start.qdd[i]) > a_lim) {
      return refuse(PlanStatus::invalid_input, i, "the start acceleration is beyond its limit");
    }
    // Taking the acceleration to zero as fast as possible still moves the velocity on to v_stop:
    // beyond the limit, no trajectory keeps the velocity limit.
    const double v_stop =
        start.qd[i] + start.qdd[i] * std::fabs(start.qdd[i]) / (2.0 * limits.jerk_rad_s3[i]);
    if (std::fabs(v_stop) > v_lim) {
      return refuse(PlanStatus::invalid_input, i,
                    "the start acceleration carries the velocity beyond its limit even at the "
                    "jerk limit");
    }
  }
  // Each axis: the fastest profile that stays within the position limits, judged on the profile
  // itself (a reversing move brakes at the limits and needs less room than a stop; where no
  // profile of the family fits, the hardest brake first). None: no trajectory within the limits
  // reaches the target without leaving them.
  std::array<AxisMove, kNumJoints> moves;
  std::array<AxisProfile, kNumJoints> axes;
  double duration = options.min_duration_s;
  for (int i = 0; i < kNumJoints; ++i) {
    const AxisState s{start.q[i], start.qd[i], start.qdd[i]};
    const AxisRange range{limits.lower_rad[i], limits.upper_rad[i]};
    const ScurveStatus status =
        plan_axis_move(axis_limits(limits, i, speed_fraction), s, target[i], range, moves[i]);
    if (status == ScurveStatus::out_of_range) {
      return refuse(PlanStatus::out_of_limits, i,
                    "even the hardest braking from the start velocity passes the position limit: "
                    "no move to the target stays within it");
    }
    if (status != ScurveStatus::ok) {
      return refuse(PlanStatus::infeasible, i, "no profile satisfies the limits");
    }
    axes[i] = moves[i].fastest;
    duration = std::max(duration, axes[i].duration_s());
  }
  // Stretch the faster axes to the common duration (KUKA PTP synchronisation), so that all arrive
  // together. An axis that cannot last exactly that long (one that must brake exactly onto its
  // target has a gap of durations above its fastest) moves the common duration to the next one
  // it can, and every axis is stretched to that instead (as Ruckig skips blocked intervals).
  for (int round = 0; round < 2 * kNumJoints + 2; ++round) {
    bool moved = false;
    for (int i = 0; i < kNumJoints && !moved; ++i) {
      if (axes[i].duration_s() >= duration * (1.0 - 1e-9) &&
          axes[i].duration_s() <= duration * (1.0 + 1e-9)) {
        continue;
      }
      if (plan_axis_timed(moves[i], duration, axes[i]) == ScurveStatus::ok) {
        continue;
      }
      const double next = axis_next_feasible_duration(moves[i], duration);
      if (!(next > duration)) {
        return refuse(PlanStatus::infeasible, i,
                      "no profile of this axis lasts as long as the slowest axis needs");
      }
      duration = next;
      moved = true;
    }
    if (!moved) {
      break;
    }
  }
  out.set_profiles(axes);
  return refuse(PlanStatus::ok, -1, "");
}

PlanStatus plan_stop(const JointLimits& limits, const JointState& start, Trajectory& out) noexcept {
  if (!valid_limits(limits) || !finite(start.q) || !finite(start.qd) || !finite(start.qdd)) {
    return PlanStatus::invalid_input;
  }
  std::array<AxisProfile, kNumJoints> axes;
  bool inside = true;
  for (int i = 0; i < kNumJoints; ++i) {
    const AxisState s{start.q[i], start.qd[i], start.qdd[i]};
    if (plan_axis_stop(axis_limits(limits, i, 1.0), s, axes[i]) != ScurveStatus::ok) {
      return PlanStatus::invalid_input;
    }
    inside = inside && within_position(limits, i, axes[i]);
  }
  out.set_profiles(axes);
  return inside ? PlanStatus::ok : PlanStatus::out_of_limits;
}

}  // namespace kr210::motion
