#include "kr210/streaming/tracker.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace kr210::streaming {
namespace {

// One axis in the error frame: bring (p, v, a) to rest at 0, time-optimal within the family
// "velocity change to a peak vp, cruise at vp, velocity change to 0" (the shape of the
// time-optimal jerk-limited to-rest motion), every piece at the jerk limit. Closed form per
// velocity change; vp by a bracketed root search on the distance, which is monotone on the two
// pieces searched. O(1), a few dozen flops per iteration, no allocation.

struct Piece {
  double duration = 0.0;
  double jerk = 0.0;
};

struct Plan {
  std::array<Piece, 7> pieces{};
  int count = 0;
  double duration = 0.0;
  double distance = 0.0;
};

struct Motion {
  double p, v, a;
};

Motion integrate(const Motion& m, double jerk, double t) noexcept {
  return {m.p + m.v * t + 0.5 * m.a * t * t + jerk * t * t * t / 6.0,
          m.v + m.a * t + 0.5 * jerk * t * t, m.a + jerk * t};
}

// Appends the time-optimal change from (v0, a0) to (v1, 0) under (A, J): jerk +-J to the peak
// acceleration, hold it if it hits A, jerk back to 0.
void velocity_change(double v0, double a0, double v1, double A, double J, Plan& plan) noexcept {
  const double v_ramp = v0 + a0 * std::abs(a0) / (2.0 * J);
  const double s = v1 >= v_ramp ? 1.0 : -1.0;
  const double a0s = s * a0;
  const double dv = s * (v1 - v0);
  double ap = std::sqrt(std::max(0.0, J * dv + 0.5 * a0s * a0s));
  double hold = 0.0;
  if (ap > A) {
    ap = A;
    hold = std::max(0.0, (dv - (2.0 * A * A - a0s * a0s) / (2.0 * J)) / A);
  }
  const double t1 = std::max(0.0, (ap - a0s) / J);
  const double t3 = ap / J;
  plan.pieces[static_cast<std::size_t>(plan.count++)] = {t1, s * J};
  plan.pieces[static_cast<std::size_t>(plan.count++)] = {hold, 0.0};
  plan.pieces[static_cast<std::size_t>(plan.count++)] = {t3, -s * J};
}

// The whole to-rest plan through peak vp (cruise_s at vp), with its distance and duration.
void build(const Motion& m, double vp, double cruise_s, double A, double J, Plan& plan) noexcept {
  plan.count = 0;
  velocity_change(m.v, m.a, vp, A, J, plan);
  plan.pieces[static_cast<std::size_t>(plan.count++)] = {cruise_s, 0.0};
  velocity_change(vp, 0.0, 0.0, A, J, plan);
  Motion x{0.0, m.v, m.a};
  double t = 0.0;
  for (int i = 0; i < plan.count; ++i) {
    const Piece& pc = plan.pieces[static_cast<std::size_t>(i)];
    x = integrate(x, pc.jerk, pc.duration);
    t += pc.duration;
  }
  plan.distance = x.p;
  plan.duration = t;
}

double distance_through(const Motion& m, double vp, double A, double J) noexcept {
  Plan plan;
  build(m, vp, 0.0, A, J, plan);
  return plan.distance;
}

// vp in [lo, hi] with distance_through(vp) = goal, where d(lo) <= goal <= d(hi) (Illinois).
double solve_peak(const Motion& m, double goal, double lo, double hi, double d_lo, double d_hi,
                  double A, double J) noexcept {
  double f_lo = d_lo - goal;
  double f_hi = d_hi - goal;
  int side = 0;
  // 1e-10 rad of distance is far below what a drive resolves; the next cycle plans again anyway.
  for (int i = 0; i < 40 && hi - lo > 1e-10; ++i) {
    const double denom = f_hi - f_lo;
    double x = denom != 0.0 ? hi - f_hi * (hi - lo) / denom : 0.5 * (lo + hi);
    if (!(x > lo && x < hi)) {
      x = 0.5 * (lo + hi);
    }
    const double f = distance_through(m, x, A, J) - goal;
    if (std::abs(f) < 1e-10) {
      return x;
    }
    if ((f < 0.0) == (f_lo < 0.0)) {
      lo = x;
      f_lo = f;
      if (side == -1) {
        f_hi *= 0.5;
      }
      side = -1;
    } else {
      hi = x;
      f_hi = f;
      if (side == 1) {
        f_lo *= 0.5;
      }
      side = 1;
    }
  }
  return std::abs(f_lo) < std::abs(f_hi) ? lo : hi;
}

// The plan that brings the error m to rest at 0 under (V, A, J).
void plan_to_rest(const Motion& m, double V, double A, double J, Plan& plan) noexcept {
  const double goal = -m.p;  // distance to travel
  if (m.p == 0.0 && m.v == 0.0 && m.a == 0.0) {
    plan.count = 0;
    plan.duration = 0.0;
    plan.distance = 0.0;
    return;
  }
  const double d_top = distance_through(m, V, A, J);
  if (goal >= d_top) {
    build(m, V, (goal - d_top) / V, A, J, plan);
    return;
  }
  const double d_bottom = distance_through(m, -V, A, J);
  if (goal <= d_bottom) {
    build(m, -V, (d_bottom - goal) / V, A, J, plan);
    return;
  }
  // The peaks between 0 and the velocity the axis coasts to (v_ramp) are two-stage brakes, never
  // faster; the distance is monotone on [-V, min(0, v_ramp)] and on [max(0, v_ramp), V].
  const double v_ramp = std::clamp(m.v + m.a * std::abs(m.a) / (2.0 * J), -V, V);
  const double lo_end = std::min(0.0, v_ramp);
  const double hi_start = std::max(0.0, v_ramp);
  const double d_lo_end = distance_through(m, lo_end, A, J);
  const double d_hi_start = distance_through(m, hi_start, A, J);
  double vp = 0.0;
  if (goal >= d_hi_start) {
    vp = solve_peak(m, goal, hi_start, V, d_hi_start, d_top, A, J);
  } else if (goal <= d_lo_end) {
    vp = solve_peak(m, goal, -V, lo_end, d_bottom, d_lo_end, A, J);
  } else {
    // Between the pieces (only with a start acceleration): the nearer end; the next cycle plans
    // again from where this one leads.
    vp = std::abs(goal - d_hi_start) < std::abs(goal - d_lo_end) ? hi_start : lo_end;
  }
  build(m, vp, 0.0, A, J, plan);
}

// The state `t` into the plan, and the jerk there.
Motion sample(const Plan& plan, const Motion& m, double t, double& jerk) noexcept {
  Motion x = m;
  jerk = 0.0;
  double left = t;
  for (int i = 0; i < plan.count && left > 0.0; ++i) {
    const Piece& pc = plan.pieces[static_cast<std::size_t>(i)];
    const double dt = std::min(left, pc.duration);
    x = integrate(x, pc.jerk, dt);
    if (dt > 0.0) {
      jerk = pc.jerk;
    }
    left -= dt;
  }
  return x;
}

}  // namespace

void Tracker::set_limits(const kinematics::JointLimits& limits, double speed_fraction) noexcept {
  const double s = std::clamp(speed_fraction, 1e-3, 1.0);
  for (int j = 0; j < kNumJoints; ++j) {
    axis_[j].velocity = limits.velocity_rad_s[j] * s;
    axis_[j].acceleration = limits.acceleration_rad_s2[j] * s * s;
    axis_[j].jerk = limits.jerk_rad_s3[j] * s * s * s;
  }
}

void Tracker::reset(const motion::JointState& state) noexcept {
  state_ = state;
  state_.qddd.setZero();
  time_to_target_s_ = 0.0;
}

const motion::JointState& Tracker::step(const JointVector& reference_q,
                                        const JointVector& reference_qd, double period_s) noexcept {
  double longest = 0.0;
  for (int j = 0; j < kNumJoints; ++j) {
    const double V = axis_[j].velocity;
    const double A = axis_[j].acceleration;
    const double J = axis_[j].jerk;
    const double v_cap = 0.95 * V;
    const double rv =
        std::isfinite(reference_qd[j]) ? std::clamp(reference_qd[j], -v_cap, v_cap) : 0.0;
    const Motion e{state_.q[j] - reference_q[j], state_.qd[j] - rv,
                   std::clamp(state_.qdd[j], -A, A)};
    if (!(std::isfinite(e.p) && std::isfinite(e.v) && std::isfinite(e.a))) {
      continue;  // hold: the command check of the controller faults on it
    }
    Plan plan;
    plan_to_rest(e, V - std::abs(rv), A, J, plan);
    double jerk = 0.0;
    Motion next = sample(plan, e, period_s, jerk);
    if (plan.duration <= period_s) {
      next = {0.0, 0.0, 0.0};  // on the reference from here on
      jerk = 0.0;
    }
    state_.q[j] = reference_q[j] + rv * period_s + next.p;
    state_.qd[j] = rv + next.v;
    state_.qdd[j] = next.a;
    state_.qddd[j] = jerk;
    longest = std::max(longest, plan.duration);
  }
  time_to_target_s_ = longest;
  return state_;
}

}  // namespace kr210::streaming
