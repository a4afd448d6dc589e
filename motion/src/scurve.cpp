// One-axis jerk-limited profiles. The building block is the time-optimal change of velocity from
// (v0, a0) to (vt, 0) under |a| <= a_max, |j| <= j_max, which has a closed form of at most three
// pieces (jerk, hold, jerk). A move to rest is "change to a peak velocity vp, cruise at vp, change
// to zero"; its displacement grows monotonically with vp, so the fastest move and the stretched
// moves are found by a bracketed root search on vp.
#include "kr210/motion/scurve.hpp"

#include <algorithm>
#include <cmath>

namespace kr210::motion {

AxisState integrate(const AxisState& s, double jerk, double t_s) noexcept {
  const double t = t_s;
  return {s.p + t * (s.v + t * (0.5 * s.a + t * (jerk / 6.0))), s.v + t * (s.a + t * 0.5 * jerk),
          s.a + t * jerk};
}

void AxisProfile::reset(const AxisState& start) noexcept {
  count_ = 0;
  duration_s_ = 0.0;
  start_ = start;
  end_ = start;
  cursor_ = start;
}

void AxisProfile::set_rest(double position) noexcept {
  reset({position, 0.0, 0.0});
}

void AxisProfile::push(double duration_s, double jerk) noexcept {
  if (!(duration_s > 0.0) || count_ >= kMaxSegments) {
    return;
  }
  segments_[count_] = {duration_s_, duration_s, jerk, cursor_};
  cursor_ = integrate(cursor_, jerk, duration_s);
  duration_s_ += duration_s;
  ++count_;
  end_ = cursor_;
}

void AxisProfile::finish(const AxisState& end) noexcept {
  end_ = end;
}

AxisState AxisProfile::sample(double t_s) const noexcept {
  if (!(t_s < duration_s_)) {
    return end_;
  }
  if (!(t_s > 0.0)) {
    return start_;
  }
  int i = count_ - 1;
  while (i > 0 && segments_[i].t0_s > t_s) {
    --i;
  }
  const Segment& s = segments_[i];
  return integrate(s.start, s.jerk, t_s - s.t0_s);
}

double AxisProfile::jerk_at(double t_s) const noexcept {
  if (!(t_s < duration_s_) || t_s < 0.0) {
    return 0.0;
  }
  int i = count_ - 1;
  while (i > 0 && segments_[i].t0_s > t_s) {
    --i;
  }
  return segments_[i].jerk;
}

void AxisProfile::position_range(double& min_p, double& max_p) const noexcept {
  min_p = std::min(start_.p, end_.p);
  max_p = std::max(start_.p, end_.p);
  for (int i = 0; i < count_; ++i) {
    const Segment& s = segments_[i];
    const AxisState e = integrate(s.start, s.jerk, s.duration_s);
    min_p = std::min({min_p, s.start.p, e.p});
    max_p = std::max({max_p, s.start.p, e.p});
    // Interior extremes of p are where v(t) = v + a t + j t^2 / 2 = 0.
    double roots[2];
    int n = 0;
    if (s.jerk == 0.0) {
      if (s.start.a != 0.0) {
        roots[n++] = -s.start.v / s.start.a;
      }
    } else {
      const double disc = s.start.a * s.start.a - 2.0 * s.jerk * s.start.v;
      if (disc >= 0.0) {
        const double r = std::sqrt(disc);
        roots[n++] = (-s.start.a + r) / s.jerk;
        roots[n++] = (-s.start.a - r) / s.jerk;
      }
    }
    for (int k = 0; k < n; ++k) {
      if (roots[k] > 0.0 && roots[k] < s.duration_s) {
        const double p = integrate(s.start, s.jerk, roots[k]).p;
        min_p = std::min(min_p, p);
        max_p = std::max(max_p, p);
      }
    }
  }
}

namespace {

struct Piece {
  double t = 0.0;
  double j = 0.0;
};

/// Time-optimal (v0, a0) -> (vt, 0): pieces, duration and displacement.
struct VelocityChange {
  Piece pieces[3];
  double duration_s = 0.0;
  double displacement = 0.0;
};

VelocityChange velocity_change(double v0, double a0, double vt, double a_max,
                               double j_max) noexcept {
  // Bringing a to zero at once ends at v_stop; whether vt lies above or below decides whether the
  // acceleration must go positive or negative. Mirror so that it goes positive.
  const double v_stop = v0 + a0 * std::fabs(a0) / (2.0 * j_max);
  const double d = vt >= v_stop ? 1.0 : -1.0;
  const double a0m = d * a0;
  const double dv = d * (vt - v0);
  double ap = 0.0;
  double t1 = 0.0;
  double j1 = j_max;
  double th = 0.0;
  if (a0m > a_max) {
    ap = a_max;
    t1 = (a0m - a_max) / j_max;
    j1 = -j_max;
    th = (dv - a0m * a0m / (2.0 * j_max)) / a_max;
  } else {
    ap = std::sqrt(std::max(0.0, (2.0 * j_max * dv + a0m * a0m) * 0.5));
    if (ap > a_max) {
      ap = a_max;
      th = (dv - (2.0 * a_max * a_max - a0m * a0m) / (2.0 * j_max)) / a_max;
    }
    t1 = (ap - a0m) / j_max;
  }
  VelocityChange out;
  out.pieces[0] = {std::max(0.0, t1), d * j1};
  out.pieces[1] = {std::max(0.0, th), 0.0};
  out.pieces[2] = {ap / j_max, -d * j_max};
  AxisState s{0.0, v0, a0};
  for (const Piece& piece : out.pieces) {
    s = integrate(s, piece.j, piece.t);
    out.duration_s += piece.t;
  }
  out.displacement = s.p;
  return out;
}

bool valid_limits(const AxisLimits& l) noexcept {
  return std::isfinite(l.velocity) && std::isfinite(l.acceleration) && std::isfinite(l.jerk) &&
         l.velocity > 0.0 && l.acceleration > 0.0 && l.jerk > 0.0;
}

bool finite_state(const AxisState& s) noexcept {
  return std::isfinite(s.p) && std::isfinite(s.v) && std::isfinite(s.a);
}

/// Accelerate-cruise-decelerate through peak velocity vp (a = 0 at the peak).
struct Candidate {
  VelocityChange up;
  VelocityChange down;
  double residual = 0.0;  ///< displacement the cruise must cover
};

Candidate candidate(const AxisLimits& l, const AxisState& s, double distance, double vp) noexcept {
  Candidate c;
  c.up = velocity_change(s.v, s.a, vp, l.acceleration, l.jerk);
  c.down = velocity_change(vp, 0.0, 0.0, l.acceleration, l.jerk);
  c.residual = distance - c.up.displacement - c.down.displacement;
  return c;
}

void build(const AxisState& start, double target, const Candidate& c, double cruise_s, double vp,
           AxisProfile& out) noexcept {
  out.reset(start);
  for (const Piece& piece : c.up.pieces) {
    out.push(piece.t, piece.j);
  }
  // A cruise is exactly a zero-jerk piece at velocity vp (the up-change ends there with a = 0).
  (void)vp;
  out.push(cruise_s, 0.0);
  for (const Piece& piece : c.down.pieces) {
    out.push(piece.t, piece.j);
  }
  out.finish({target, 0.0, 0.0});
}

/// Illinois (modified regula falsi) on a bracket [lo, hi] with f(lo) < 0 < f(hi) (either order
/// of lo and hi). Keeps the bracket; returns it narrowed.
template <typename F>
void narrow(F&& f, double& neg, double& f_neg, double& pos, double& f_pos) noexcept {
  int side = 0;
  for (int iter = 0; iter < 200; ++iter) {
    const double width = std::fabs(pos - neg);
    if (width <= 1e-15 * std::max(std::fabs(pos), std::fabs(neg)) || width < 1e-300) {
      return;
    }
    double x = (neg * f_pos - pos * f_neg) / (f_pos - f_neg);
    // Fall back to bisection when the secant step lands on or outside the bracket.
    const double lo = std::min(neg, pos);
    const double hi = std::max(neg, pos);
    if (!(x > lo && x < hi) || (iter % 8 == 7)) {
      x = 0.5 * (neg + pos);
      if (!(x > lo && x < hi)) {
        return;
      }
    }
    const double fx = f(x);
    if (fx == 0.0) {
      neg = pos = x;
      f_neg = f_pos = 0.0;
      return;
    }
    if (fx < 0.0) {
      neg = x;
      f_neg = fx;
      if (side == -1) {
        f_pos *= 0.5;
      }
      side = -1;
    } else {
      pos = x;
      f_pos = fx;
      if (side == +1) {
        f_neg *= 0.5;
      }
      side = +1;
    }
  }
}

}  // namespace

ScurveStatus plan_axis_stop(const AxisLimits& limits, const AxisState& start,
                            AxisProfile& out) noexcept {
  if (!valid_limits(limits) || !finite_state(start)) {
    return ScurveStatus::invalid_input;
  }
  const VelocityChange c = velocity_change(start.v, start.a, 0.0, limits.acceleration, limits.jerk);
  out.reset(start);
  for (const Piece& piece : c.pieces) {
    out.push(piece.t, piece.j);
  }
  out.finish({start.p + c.displacement, 0.0, 0.0});
  return ScurveStatus::ok;
}

namespace {

/// Peak velocity of the fastest accelerate-cruise-decelerate move, with its candidate and cruise.
double fastest_peak(const AxisLimits& limits, const AxisState& start, double distance, Candidate& c,
                    double& cruise) noexcept {
  const double vmax = limits.velocity;
  c = candidate(limits, start, distance, vmax);
  if (c.residual >= 0.0) {
    cruise = c.residual / vmax;
    return vmax;
  }
  const Candidate c_max = c;
  c = candidate(limits, start, distance, -vmax);
  if (c.residual <= 0.0) {
    cruise = c.residual / -vmax;
    return -vmax;
  }
  // f(vp) = displacement without cruise - distance is non-decreasing in vp, and
  // f(-vmax) < 0 < f(vmax): the peak velocity of the move without cruise lies between.
  auto f = [&](double vp) { return -candidate(limits, start, distance, vp).residual; };
  double neg = -vmax;
  double f_neg = -c.residual;
  double pos = vmax;
  double f_pos = -c_max.residual;
  narrow(f, neg, f_neg, pos, f_pos);
  // Pick the side whose residual has the sign of vp, so the cruise time is >= 0: residual > 0
  // (f < 0) for vp > 0, residual < 0 (f > 0) for vp < 0.
  const double x = 0.5 * (pos + neg) > 0.0 ? neg : pos;
  c = candidate(limits, start, distance, x);
  cruise = std::fabs(x) > 1e-12 * vmax ? std::max(0.0, c.residual / x) : 0.0;
  return x;
}

}  // namespace

namespace {

/// Time to accelerate from rest to velocity w > 0 (with a = 0 at w), closed form.
double rest_ramp_time(double w, const AxisLimits& l) noexcept {
  return w >= l.acceleration * l.acceleration / l.jerk
             ? w / l.acceleration + l.acceleration / l.jerk
             : 2.0 * std::sqrt(w / l.jerk);
}

/// Peak velocity of the fastest rest-to-rest move over distance d > 0, closed form.
double rest_fastest_peak(double d, const AxisLimits& l) noexcept {
  const double v = l.velocity;
  const double a = l.acceleration;
  const double j = l.jerk;
  if (d >= v * rest_ramp_time(v, l)) {
    return v;  // cruises at v
  }
  if (d >= 2.0 * a * a * a / (j * j)) {
    return 0.5 * a * (-a / j + std::sqrt(a * a / (j * j) + 4.0 * d / a));  // reaches a
  }
  return std::cbrt(d * d * j / 4.0);  // d = 2 w^(3/2) / sqrt(j)
}

}  // namespace

ScurveStatus plan_axis_fastest(const AxisLimits& limits, const AxisState& start, double target,
                               AxisProfile& out) noexcept {
  if (!valid_limits(limits) || !finite_state(start) || !std::isfinite(target)) {
    return ScurveStatus::invalid_input;
  }
  const double distance = target - start.p;
  if (start.v == 0.0 && start.a == 0.0 && distance == 0.0) {
    out.set_rest(target);
    return ScurveStatus::ok;
  }
  Candidate c;
  double cruise = 0.0;
  double vp = 0.0;
  if (start.v == 0.0 && start.a == 0.0) {
    // From rest the peak velocity has a closed form; no search needed.
    vp = std::copysign(rest_fastest_peak(std::fabs(distance), limits), distance);
    c = candidate(limits, start, distance, vp);
    cruise = std::max(0.0, c.residual / vp);
  } else {
    vp = fastest_peak(limits, start, distance, c, cruise);
  }
  build(start, target, c, cruise, vp, out);
  return ScurveStatus::ok;
}

namespace {

/// Total time of the candidate through vp (vp != 0) with the cruise covering the residual;
/// negative when the cruise would have to run backwards.
double candidate_time(const AxisLimits& l, const AxisState& s, double distance, double vp,
                      Candidate& c) noexcept {
  c = candidate(l, s, distance, vp);
  const double cruise = c.residual / vp;
  if (cruise < -1e-12) {
    return -1.0;
  }
  return c.up.duration_s + c.down.duration_s + std::max(0.0, cruise);
}

/// Searches vp in the open interval between 0 and `edge` (same sign) for total time T.
bool timed_on_branch(const AxisLimits& l, const AxisState& start, double target, double T,
                     double edge, AxisProfile& out) noexcept {
  const double distance = target - start.p;
  Candidate c;
  const double t_edge = candidate_time(l, start, distance, edge, c);
  if (t_edge < 0.0 || t_edge > T * (1.0 + 1e-12)) {
    return false;
  }
  const double near_zero = edge * 1e-13;
  const double t_zero = candidate_time(l, start, distance, near_zero, c);
  if (t_zero >= 0.0 && t_zero < T) {
    return false;
  }
  // g(vp) = T - time(vp): negative near zero (too slow), >= 0 at the edge.
  auto g = [&](double vp) {
    Candidate cc;
    const double t = candidate_time(l, start, distance, vp, cc);
    return t < 0.0 ? -1.0 : T - t;
  };
  double neg = near_zero;
  double f_neg = t_zero < 0.0 ? -1.0 : T - t_zero;
  double pos = edge;
  double f_pos = T - t_edge;
  if (f_pos > 0.0) {
    narrow(g, neg, f_neg, pos, f_pos);
  }
  // The root side with time <= T keeps the cruise non-negative; take it (the axis is at most a
  // rounding error early and then rests).
  const double vp = pos;
  c = candidate(l, start, distance, vp);
  build(start, target, c, std::max(0.0, c.residual / vp), vp, out);
  return true;
}

}  // namespace

ScurveStatus plan_axis_timed(const AxisLimits& limits, const AxisState& start, double target,
                             double duration_s, AxisProfile& out) noexcept {
  if (!valid_limits(limits) || !finite_state(start) || !std::isfinite(target) ||
      !std::isfinite(duration_s)) {
    return ScurveStatus::invalid_input;
  }
  const double distance = target - start.p;
  if (start.v == 0.0 && start.a == 0.0 && distance == 0.0) {
    out.set_rest(target);
    return ScurveStatus::ok;
  }
  // Lower the peak velocity from that of the fastest move towards zero: the time grows without
  // bound unless the axis brakes exactly onto the target (then no slower move of this family
  // exists, infeasible).
  if (start.v == 0.0 && start.a == 0.0) {
    // From rest: time(w) = d / w + ramp(w), decreasing in w; search on that closed form.
    const double d = std::fabs(distance);
    const double w_fast = rest_fastest_peak(d, limits);
    double pos = w_fast;
    double f_pos = duration_s - (d / w_fast + rest_ramp_time(w_fast, limits));
    if (f_pos < -1e-12 * duration_s) {
      return ScurveStatus::infeasible;
    }
    if (f_pos > 0.0) {
      double neg = d / duration_s;
      double f_neg = -rest_ramp_time(neg, limits);
      auto h = [&](double w) { return duration_s - (d / w + rest_ramp_time(w, limits)); };
      narrow(h, neg, f_neg, pos, f_pos);
    }
    const double vp = std::copysign(pos, distance);
    const Candidate c = candidate(limits, start, distance, vp);
    build(start, target, c, std::max(0.0, c.residual / vp), vp, out);
    return ScurveStatus::ok;
  }
  Candidate c;
  double cruise = 0.0;
  const double vp = fastest_peak(limits, start, distance, c, cruise);
  if (vp != 0.0 && timed_on_branch(limits, start, target, duration_s, vp, out)) {
    return ScurveStatus::ok;
  }
  return ScurveStatus::infeasible;
}

double axis_next_feasible_duration(const AxisLimits& limits, const AxisState& start, double target,
                                   double at_least_s) noexcept {
  AxisProfile p;
  if (plan_axis_timed(limits, start, target, at_least_s, p) == ScurveStatus::ok) {
    return at_least_s;
  }
  // Coarse scan upward; the gaps of this family only appear in degenerate cases.
  double t = at_least_s;
  for (int i = 0; i < 60; ++i) {
    t = t * 1.05 + 1e-6;
    if (plan_axis_timed(limits, start, target, t, p) == ScurveStatus::ok) {
      return t;
    }
  }
  return -1.0;
}

}  // namespace kr210::motion
