// One-axis jerk-limited profiles. The building block is the time-optimal change of velocity from
// (v0, a0) to (vt, 0) under |a| <= a_max, |j| <= j_max, which has a closed form of at most three
// pieces (jerk, hold, jerk). A move to rest is "change to a peak velocity vp, cruise at vp, change
// to zero". The fastest move is the fastest of every such profile: a cruise at +-v_max, or no
// cruise and vp a root of the displacement equation (several roots when the axis starts moving;
// see fastest_peak), and of the profiles without any zero-acceleration point that a braking start
// has (see lead_in). Stretched moves search vp between 0 and the fastest peak.
#include "kr210/motion/scurve.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kr210::motion {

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

bool AxisProfile::push(double duration_s, double jerk) noexcept {
  if (!(duration_s > 0.0)) {
    return true;
  }
  if (count_ >= kMaxSegments) {
    return false;
  }
  segments_[count_] = {duration_s_, duration_s, jerk, cursor_};
  cursor_ = integrate(cursor_, jerk, duration_s);
  duration_s_ += duration_s;
  ++count_;
  end_ = cursor_;
  return true;
}

void AxisProfile::finish(const AxisState& end) noexcept {
  end_ = end;
}

AxisState AxisProfile::sample(double t_s) const noexcept {
  double jerk = 0.0;
  return sample(t_s, jerk);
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
  double lo = std::min(start_.p, end_.p);
  double hi = std::max(start_.p, end_.p);
  for (int i = 0; i < count_; ++i) {
    const Segment& s = segments_[i];
    // A segment's end is the next one's start (push() integrates exactly that); only the last
    // one's is integrated here.
    const AxisState e =
        i + 1 < count_ ? segments_[i + 1].start : integrate(s.start, s.jerk, s.duration_s);
    lo = std::min(lo, std::min(s.start.p, e.p));
    hi = std::max(hi, std::max(s.start.p, e.p));
    // Interior extremes of p are where v(t) = v + a t + j t^2 / 2 = 0. None when v has one sign
    // at both ends and at its own extreme inside (t = -a / j): the common case, no square root.
    const bool same_sign = (s.start.v > 0.0 && e.v > 0.0) || (s.start.v < 0.0 && e.v < 0.0);
    if (same_sign) {
      if (s.jerk == 0.0) {
        continue;
      }
      const double tv = -s.start.a / s.jerk;
      if (!(tv > 0.0 && tv < s.duration_s)) {
        continue;
      }
      const double v_ext = s.start.v + 0.5 * s.start.a * tv;
      if ((v_ext > 0.0) == (s.start.v > 0.0) && v_ext != 0.0) {
        continue;
      }
    }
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
        lo = std::min(lo, p);
        hi = std::max(hi, p);
      }
    }
  }
  min_p = lo;
  max_p = hi;
}

namespace {

// Rounding allowance of the position-range checks [position unit].
constexpr double kRangeTolerance = 1e-9;

struct Piece {
  double t = 0.0;
  double j = 0.0;
};

/// Time-optimal (v0, a0) -> (vt, 0): pieces, duration and displacement.
struct VelocityChange {
  Piece pieces[3];
  double duration_s = 0.0;
  double displacement = 0.0;
  // Derivatives of duration and displacement with respect to the end velocity (for the Newton
  // steps of the root searches; dropped by the compiler where unused, the changes are inline).
  double d_duration = 0.0;
  double d_displacement = 0.0;
};

[[gnu::always_inline]] inline VelocityChange velocity_change(double v0, double a0, double vt,
                                                             double a_max, double j_max) noexcept {
  // Bringing a to zero at once ends at v_stop; whether vt lies above or below decides whether the
  // acceleration must go positive or negative. Mirror so that it goes positive.
  const double inv_j = 1.0 / j_max;
  const double v_stop = v0 + 0.5 * a0 * std::fabs(a0) * inv_j;
  const double d = vt >= v_stop ? 1.0 : -1.0;
  const double a0m = d * a0;
  const double dv = d * (vt - v0);
  double ap = 0.0;
  double t1 = 0.0;
  double j1 = j_max;
  double th = 0.0;
  bool hold = true;
  if (a0m > a_max) {
    ap = a_max;
    t1 = (a0m - a_max) * inv_j;
    j1 = -j_max;
    th = (dv - 0.5 * a0m * a0m * inv_j) / a_max;
  } else {
    ap = std::sqrt(std::max(0.0, j_max * dv + 0.5 * a0m * a0m));
    if (ap > a_max) {
      ap = a_max;
      th = (dv - (a_max * a_max - 0.5 * a0m * a0m) * inv_j) / a_max;
    } else {
      hold = false;
    }
    t1 = (ap - a0m) * inv_j;
  }
  VelocityChange out;
  t1 = std::max(0.0, t1);
  th = std::max(0.0, th);
  const double t3 = ap * inv_j;
  out.pieces[0] = {t1, d * j1};
  out.pieces[1] = {th, 0.0};
  out.pieces[2] = {t3, -d * j_max};
  // The three pieces integrated in closed form (the state at the end of each, inline).
  const double jm1 = d * j1;
  const double a1 = a0 + jm1 * t1;
  const double v1 = v0 + t1 * (a0 + 0.5 * jm1 * t1);
  const double p1 = t1 * (v0 + t1 * (0.5 * a0 + t1 * (jm1 / 6.0)));
  const double v2 = v1 + a1 * th;
  const double p2 = p1 + th * (v1 + 0.5 * a1 * th);
  out.displacement = p2 + t3 * (v2 + t3 * (0.5 * a1 - t3 * (d * j_max / 6.0)));
  out.duration_s = t1 + th + t3;
  if (hold) {
    // Only the hold grows with vt (d vt = a1 d th); the displacement by the velocity after it.
    const double dth = th > 0.0 ? d / a_max : 0.0;
    out.d_duration = dth;
    out.d_displacement = dth * (v2 + a1 * t3);
  } else if (ap > 0.0) {
    // t1 and t3 both grow by d / (2 ap) per unit of vt; dp/dt3 is the end velocity vt, dp/dt1
    // the velocity carried through the last piece.
    const double k = 0.5 * d / ap;
    out.d_duration = 2.0 * k;
    out.d_displacement = k * (v1 + a1 * t3 + 0.5 * jm1 * t3 * t3 + vt);
  }
  return out;
}

/// velocity_change(vp, 0, 0, ...): from a = 0 to a = 0 the acceleration pulse is symmetric, so
/// the displacement is the mean velocity vp / 2 times the duration; closed form, no integration.
[[gnu::always_inline]] inline VelocityChange velocity_to_rest(double vp, double a_max,
                                                              double j_max) noexcept {
  const double w = std::fabs(vp);
  const double d = vp > 0.0 ? -1.0 : 1.0;  // sign of the braking jerk's first piece
  VelocityChange out;
  double ramp = 0.0;
  double hold = 0.0;
  if (w * j_max >= a_max * a_max) {
    ramp = a_max / j_max;
    hold = w / a_max - ramp;
  } else {
    ramp = std::sqrt(w / j_max);
  }
  out.pieces[0] = {ramp, d * j_max};
  out.pieces[1] = {hold, 0.0};
  out.pieces[2] = {ramp, -d * j_max};
  out.duration_s = 2.0 * ramp + hold;
  out.displacement = 0.5 * vp * out.duration_s;
  if (hold > 0.0 || (w * j_max >= a_max * a_max && w > 0.0)) {
    out.d_duration = -d / a_max;
    out.d_displacement = 0.5 * out.duration_s + 0.5 * w / a_max;
  } else if (ramp > 0.0) {
    out.d_duration = -d / (j_max * ramp);
    out.d_displacement = 0.5 * out.duration_s + 0.5 * ramp;
  }
  return out;
}

bool valid_limits(const AxisLimits& l) noexcept {
  return std::isfinite(l.velocity) && std::isfinite(l.acceleration) && std::isfinite(l.jerk) &&
         l.velocity > 0.0 && l.acceleration > 0.0 && l.jerk > 0.0;
}

bool finite_state(const AxisState& s) noexcept {
  return std::isfinite(s.p) && std::isfinite(s.v) && std::isfinite(s.a);
}

/// Accelerate-cruise-decelerate through peak velocity vp (a = 0 at the peak). The searches below
/// also hand back a lead piece: where it lasts (lead_in), the profile is that piece and `up`
/// (to rest), with no cruise and `down` empty.
struct Candidate {
  VelocityChange up;
  VelocityChange down;
  double residual = 0.0;  ///< displacement the cruise must cover
};

Candidate candidate(const AxisLimits& l, const AxisState& s, double distance, double vp) noexcept {
  Candidate c;
  c.up = velocity_change(s.v, s.a, vp, l.acceleration, l.jerk);
  c.down = velocity_to_rest(vp, l.acceleration, l.jerk);
  c.residual = distance - c.up.displacement - c.down.displacement;
  return c;
}

/// What a search needs of a candidate: the residual and the two change times. The same arithmetic
/// as candidate() (both inline the changes), without keeping the pieces.
struct Eval {
  double residual = 0.0;
  double t_up = 0.0;
  double t_down = 0.0;
};

/// An Eval and the derivatives with respect to vp of the residual and of the change times.
struct EvalD {
  Eval e;
  double d_residual = 0.0;
  double d_time = 0.0;  ///< of t_up + t_down
};

[[gnu::always_inline]] inline EvalD evaluate_d(const AxisLimits& l, const AxisState& s,
                                               double distance, double vp) noexcept {
  const VelocityChange up = velocity_change(s.v, s.a, vp, l.acceleration, l.jerk);
  const VelocityChange down = velocity_to_rest(vp, l.acceleration, l.jerk);
  return {{distance - up.displacement - down.displacement, up.duration_s, down.duration_s},
          -(up.d_displacement + down.d_displacement),
          up.d_duration + down.d_duration};
}

/// evaluate_d() without the derivatives (inlined, the compiler drops their arithmetic).
Eval evaluate(const AxisLimits& l, const AxisState& s, double distance, double vp) noexcept {
  return evaluate_d(l, s, distance, vp).e;
}

[[gnu::flatten]] void build(const AxisState& start, double target, const Candidate& c,
                            double cruise_s, double vp, AxisProfile& out) noexcept {
  // Three pieces up, a cruise, three down: push() cannot run out of room.
  static_assert(AxisProfile::kMaxSegments >= 7);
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

/// build(), or where `lead` lasts the lead piece and c.up to rest (see lead_in).
void build_move(const AxisState& start, double target, const Piece& lead, const Candidate& c,
                double cruise_s, double vp, AxisProfile& out) noexcept {
  if (!(lead.t > 0.0)) {
    build(start, target, c, cruise_s, vp, out);
    return;
  }
  out.reset(start);
  out.push(lead.t, lead.j);
  for (const Piece& piece : c.up.pieces) {
    out.push(piece.t, piece.j);
  }
  out.finish({target, 0.0, 0.0});
}

/// Illinois (modified regula falsi) on a bracket [lo, hi] with f(lo) < 0 < f(hi) (either order
/// of lo and hi). Keeps the bracket; returns it narrowed.
/// Stops early once f at the positive end is at most f_tol.
template <typename F>
void narrow(F&& f, double& neg, double& f_neg, double& pos, double& f_pos,
            double f_tol = 0.0) noexcept {
  int side = 0;
  for (int iter = 0; iter < 200; ++iter) {
    const double width = std::fabs(pos - neg);
    if (width <= 1e-15 * std::max(std::fabs(pos), std::fabs(neg)) || width < 1e-300 ||
        f_pos <= f_tol) {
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

/// narrow() with Newton steps: the same contract (the bracket kept, f(neg) < 0 < f(pos), returned
/// narrowed to a relative width of 1e-15 or with f(pos) <= f_tol), for an f whose derivative is
/// known: fd(x, f, df). A regula-falsi point first, then Newton from the latest point, falling
/// back to regula falsi or bisection when a step leaves the bracket or the bracket does not
/// halve; once a step is below the width wanted, one step of that size past it closes the
/// bracket from the other side.
template <typename FD>
void narrow_newton(FD&& fd, double& neg, double& f_neg, double& pos, double& f_pos,
                   double f_tol = 0.0) noexcept {
  double x = 0.0;
  double fx = 0.0;
  double dfx = 0.0;
  bool have = false;
  double dx_old = std::fabs(pos - neg);
  double cross = 0.5;  // of the width wanted, the step across once converged on one side
  for (int iter = 0; iter < 100; ++iter) {
    const double width = std::fabs(pos - neg);
    const double tol = 1e-15 * std::max(std::fabs(pos), std::fabs(neg));
    if (width <= tol || width < 1e-300 || f_pos <= f_tol) {
      return;
    }
    const double lo = std::min(neg, pos);
    const double hi = std::max(neg, pos);
    double next = 0.0;
    bool ok = false;
    // Newton while it converges (each step at most half the one before, as in rtsafe).
    if (have && dfx != 0.0 && std::fabs(2.0 * fx) <= std::fabs(dx_old * dfx)) {
      double step = -fx / dfx;
      if (std::fabs(step) < cross * tol) {
        step = std::copysign(cross * tol, step);
        cross *= 4.0;  // if this does not cross either, rounding: a larger one next
      }
      next = x + step;
      ok = next > lo && next < hi;
    }
    if (!ok) {
      next = have ? 0.5 * (neg + pos) : (neg * f_pos - pos * f_neg) / (f_pos - f_neg);
      if (!(next > lo && next < hi)) {
        next = 0.5 * (neg + pos);
        if (!(next > lo && next < hi)) {
          return;
        }
      }
    }
    dx_old = have ? std::fabs(next - x) : width;
    x = next;
    fd(x, fx, dfx);
    have = true;
    if (fx == 0.0) {
      neg = pos = x;
      f_neg = f_pos = 0.0;
      return;
    }
    if (fx < 0.0) {
      neg = x;
      f_neg = fx;
    } else {
      pos = x;
      f_pos = fx;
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
  static_assert(AxisProfile::kMaxSegments >= 3);
  out.reset(start);
  for (const Piece& piece : c.pieces) {
    out.push(piece.t, piece.j);
  }
  out.finish({start.p + c.displacement, 0.0, 0.0});
  return ScurveStatus::ok;
}

namespace {

/// Whether the profile of candidate `c` with `cruise_s` (after `lead`) stays within `range`.
bool inside(const Candidate& c, double cruise_s, const AxisState& start, double distance,
            const AxisRange& range, const Piece& lead = {}) noexcept {
  AxisProfile p;
  build_move(start, start.p + distance, lead, c, cruise_s, 0.0, p);
  double lo = 0.0;
  double hi = 0.0;
  p.position_range(lo, hi);
  return lo >= range.lower - kRangeTolerance && hi <= range.upper + kRangeTolerance;
}

/// The time-optimal profiles without a zero-acceleration point (issue 30): a start whose
/// acceleration brakes it (a0 against v0) but not enough to stop with a taken straight to zero
/// (v_stop keeps the sign of v0) can keep a on its sign until the end: jerk towards zero for t1 <
/// |a0| / j (a0 -> a1, same sign), then the stop from there whose acceleration first grows away
/// from zero (jerk, hold at the limit, jerk back). Along the lead piece v_stop stays constant, so
/// that stop exists for every t1; t1 = 0 is the plain stop, t1 = |a0| / j the family profile
/// through vp = v_stop. The displacement grows monotonically between the two (checked over 7,000
/// random starts at 200 points each), so one root in t1 covers every distance between them; the
/// profile is monotone in position (inside any range that holds start and target). False where
/// the start has no such profile to `distance`; else the lead piece, c.up = the stop, and the
/// duration. f0 and f1: the excess (displacement - distance) at t1 = 0 and t1 = |a0| / j, the
/// no-cruise excess of the family at vp = 0 and vp = v_stop (search_peak samples both anyway).
bool lead_in(const AxisLimits& limits, const AxisState& start, double distance, double f0,
             double f1, Piece& lead, Candidate& c, double& duration_s) noexcept {
  if ((f0 > 0.0 && f1 > 0.0) || (f0 < 0.0 && f1 < 0.0)) {
    return false;
  }
  const double s = start.a > 0.0 ? 1.0 : -1.0;
  const double j = limits.jerk;
  const double t_max = std::fabs(start.a) / j;
  // Displacement after the lead piece of t1 and the stop from there, minus the distance.
  auto excess = [&](double t1, VelocityChange& stop) {
    const double jl = -s * j;
    const double a1 = t1 >= t_max ? 0.0 : start.a + jl * t1;
    const double v1 = start.v + t1 * (start.a + 0.5 * jl * t1);
    const double p1 = t1 * (start.v + t1 * (0.5 * start.a + t1 * (jl / 6.0)));
    stop = velocity_change(v1, a1, 0.0, limits.acceleration, j);
    return p1 + stop.displacement - distance;
  };
  VelocityChange stop;
  double t1 = 0.0;
  if (f0 == 0.0) {
    t1 = 0.0;
  } else if (f1 == 0.0) {
    t1 = t_max;
  } else {
    // Orient so that f(neg) < 0 < f(pos).
    double neg = f0 < 0.0 ? 0.0 : t_max;
    double f_neg = f0 < 0.0 ? f0 : f1;
    double pos = f0 < 0.0 ? t_max : 0.0;
    double f_pos = f0 < 0.0 ? f1 : f0;
    VelocityChange scratch;
    narrow([&](double t) { return excess(t, scratch); }, neg, f_neg, pos, f_pos);
    t1 = std::fabs(f_neg) < std::fabs(f_pos) ? neg : pos;
  }
  excess(t1, stop);
  lead = {t1, -s * j};
  c.up = stop;
  c.down = VelocityChange{};
  c.residual = 0.0;
  duration_s = t1 + stop.duration_s;
  return true;
}

/// The fastest accelerate-(cruise)-decelerate move over every peak velocity vp in [-vmax, vmax]:
/// a cruise at +-vmax where the distance leaves room for one, and every root of the no-cruise
/// excess g(vp) = up + down displacement - distance. g rises with vp except between 0 and the
/// velocity v_stop at which the start's acceleration runs out (there the up-change brakes towards
/// vp, longer the lower vp, while moving at vp's sign): that interval can hold several roots, so
/// it is sampled and every sign change (and every dip that crosses zero between samples) is
/// refined; the fastest root wins, not the first.
///
/// Cost: a root is only refined where it could beat the best profile found so far. Between two
/// samples both the up-change time (monotone on either side of v_stop) and the down-change time
/// (monotone in |vp|) are monotone, so the smaller end values of each bound every no-cruise
/// profile there from below; brackets are refined in the order of that bound and skipped once it
/// reaches the best time.
double search_peak(const AxisLimits& limits, const AxisState& start, double distance, Candidate& c,
                   Piece& lead, double& cruise, bool& found, const AxisRange* range) noexcept {
  const double vmax = limits.velocity;
  lead = {};
  double best_t = std::numeric_limits<double>::infinity();
  double best_vp = 0.0;
  double best_cruise = 0.0;
  // The pieces of a candidate are built only for the best so far (and for the range check).
  auto consider = [&](double vp, const Eval& e, double cruise_s) {
    const double t = e.t_up + e.t_down + cruise_s;
    if (!(t < best_t)) {
      return;
    }
    const Candidate cc = candidate(limits, start, distance, vp);
    if (range == nullptr || inside(cc, cruise_s, start, distance, *range)) {
      best_t = t;
      best_vp = vp;
      best_cruise = cruise_s;
      c = cc;
      lead = {};
    }
  };
  // Cruise at a limit: the residual must have the sign of the velocity.
  const Eval at_max = evaluate(limits, start, distance, vmax);
  if (at_max.residual >= 0.0) {
    consider(vmax, at_max, at_max.residual / vmax);
  }
  const Eval at_min = evaluate(limits, start, distance, -vmax);
  if (at_min.residual <= 0.0) {
    consider(-vmax, at_min, at_min.residual / -vmax);
  }
  // Samples of g in ascending vp: the ends, 0, v_stop and points between 0 and v_stop. Between
  // 0 and v_stop g has a single extremum (checked over 20,000 random starts at 400 points each),
  // so the sample nearest zero brackets it with its neighbours: a few samples suffice.
  constexpr int kInner = 4;
  constexpr int kMax = kInner + 4;
  double xs[kMax];
  double gs[kMax];
  double tu[kMax];  // up-change time at the sample
  double td[kMax];  // down-change time at the sample
  int n = 0;
  const double v_stop =
      std::clamp(start.v + start.a * std::fabs(start.a) / (2.0 * limits.jerk), -vmax, vmax);
  const double lo_mixed = std::min(0.0, v_stop);
  const double hi_mixed = std::max(0.0, v_stop);
  auto push = [&](double x, const Eval& e) {
    xs[n] = x;
    gs[n] = -e.residual;
    tu[n] = e.t_up;
    td[n] = e.t_down;
    ++n;
  };
  auto g_of = [&](double vp) { return -evaluate(limits, start, distance, vp).residual; };
  push(-vmax, at_min);
  if (lo_mixed > -vmax) {
    push(lo_mixed, evaluate(limits, start, distance, lo_mixed));
  }
  if (hi_mixed > lo_mixed) {
    for (int k = 1; k <= kInner; ++k) {
      const double x = lo_mixed + (hi_mixed - lo_mixed) * k / (kInner + 1.0);
      push(x, evaluate(limits, start, distance, x));
    }
    if (hi_mixed < vmax) {
      push(hi_mixed, evaluate(limits, start, distance, hi_mixed));
    }
  }
  push(vmax, at_max);
  // The profile without a zero-acceleration point (lead_in), where the start brakes without
  // stopping at a = 0 (v_stop strictly inside, on the side of v0): its ends are the samples at 0
  // and v_stop, so only a sign change between them costs a search. Found before the refinements
  // below, it prunes them. Monotone in position: inside a range that holds start and target.
  // (v_stop is not clamped where both samples are inside; the acceleration is against it.)
  if (lo_mixed > -vmax && hi_mixed < vmax && start.a * v_stop < 0.0) {
    const int i_hi = kInner + 2;  // samples: -vmax, lo_mixed, kInner inner, hi_mixed, vmax
    const double f0 = v_stop > 0.0 ? gs[1] : gs[i_hi];
    const double f1 = v_stop > 0.0 ? gs[i_hi] : gs[1];
    Piece lp;
    Candidate lc;
    double t_lead = 0.0;
    if (!(f0 > 0.0 && f1 > 0.0) && !(f0 < 0.0 && f1 < 0.0) &&
        lead_in(limits, start, distance, f0, f1, lp, lc, t_lead) && t_lead < best_t &&
        (range == nullptr ||
         (std::min(start.p, start.p + distance) >= range->lower - kRangeTolerance &&
          std::max(start.p, start.p + distance) <= range->upper + kRangeTolerance))) {
      best_t = t_lead;
      best_vp = v_stop;  // the family profile it joins, for stretching
      best_cruise = 0.0;
      c = lc;
      lead = lp;
    }
  }
  // Lower bound of the no-cruise time over [xs[i], xs[i+1]].
  auto bound = [&](int i) { return std::min(tu[i], tu[i + 1]) + std::min(td[i], td[i + 1]); };

  auto take_root = [&](double neg, double f_neg, double pos, double f_pos) {
    if (f_neg != 0.0 && f_pos != 0.0) {
      auto f = [&](double vp, double& g, double& dg) {
        const EvalD e = evaluate_d(limits, start, distance, vp);
        g = -e.e.residual;
        dg = -e.d_residual;
      };
      narrow_newton(f, neg, f_neg, pos, f_pos);
    }
    // The side whose residual has the sign of vp keeps the cruise time >= 0.
    const double x = f_neg == 0.0   ? neg
                     : f_pos == 0.0 ? pos
                                    : (0.5 * (pos + neg) > 0.0 ? neg : pos);
    const Eval e = evaluate(limits, start, distance, x);
    const double cruise_s = std::fabs(x) > 1e-12 * vmax ? std::max(0.0, e.residual / x) : 0.0;
    consider(x, e, cruise_s);
  };
  // The minimum of s g over a dip [xs[i-1], xs[i+1]] (s g(xs[i]) below both ends) by Newton
  // steps on its slope: the curvature from the slopes of the last two points, bisection of the
  // bracket where that fails. 1: the quadratic model of the last two points puts the minimum
  // above a quarter of the lowest value found (no root); 2: a point with s g <= 0 in xn, fn;
  // 0: undecided (no convergence), for the golden section to settle.
  auto dip_newton = [&](int i, double s, double& xn, double& fn) -> int {
    double lo = xs[i - 1];
    double hi = xs[i + 1];
    double xb = xs[i];
    if (xb == v_stop && v_stop != 0.0) {
      // g has a cusp at v_stop (the up-change turns its direction there) and is monotone
      // outside [lo_mixed, hi_mixed] (see above): only the half inside the mixed interval can
      // hold a lower value. Where s g falls into the cusp (clearly above its value there just
      // inside), that half holds no interior minimum (with its one extremum, a minimum inside
      // would need a maximum after it): no root. Otherwise search the half from its middle.
      const double f_cusp = s * gs[i];
      if (xb == hi_mixed) {
        hi = xb;
      } else {
        lo = xb;
      }
      const double inner = xb + 1e-6 * ((xb == hi ? lo : hi) - xb);
      const double f_inner = -s * evaluate(limits, start, distance, inner).residual;
      if (f_inner - f_cusp > 1e-9 * f_cusp) {
        return 1;
      }
      xb = 0.5 * (lo + hi);
    }
    auto f_of = [&](double x, double& f, double& df) {
      const EvalD e = evaluate_d(limits, start, distance, x);
      f = -s * e.e.residual;
      df = -s * e.d_residual;
    };
    double fb = 0.0;
    double db = 0.0;
    f_of(xb, fb, db);
    double xp = 0.0;
    double dp = 0.0;
    bool have_prev = false;
    for (int iter = 0; iter < 12; ++iter) {
      if (fb <= 0.0) {
        xn = xb;
        fn = fb;
        return 2;
      }
      if (db == 0.0) {
        return 0;
      }
      if (db > 0.0) {
        hi = std::min(hi, xb);
      } else {
        lo = std::max(lo, xb);
      }
      double x = 0.5 * (lo + hi);
      if (have_prev && xp != xb) {
        const double curvature = (dp - db) / (xp - xb);
        if (curvature > 0.0) {
          if (0.5 * db * db / curvature < 0.25 * fb) {
            return 1;
          }
          const double newton = xb - db / curvature;
          if (newton > lo && newton < hi) {
            x = newton;
          }
        }
      }
      if (!(x > lo && x < hi)) {
        return 0;
      }
      double fx = 0.0;
      double dx = 0.0;
      f_of(x, fx, dx);
      if (fx <= 0.0) {
        xn = x;
        fn = fx;
        return 2;
      }
      if (fx < fb) {
        xp = xb;
        dp = db;
        xb = x;
        fb = fx;
        db = dx;
      } else {
        // Worse than the best: the minimum lies on the best point's side of x.
        if (x < xb) {
          lo = x;
        } else {
          hi = x;
        }
        xp = x;
        dp = dx;
      }
      have_prev = true;
    }
    return 0;
  };
  // Work items: a sign change in [i, i+1] (kind 0) or a dip around sample i (kind 1), each with
  // its lower bound; refined cheapest bound first.
  struct Item {
    double lb;
    int i;
    int kind;
  };
  Item items[2 * kMax];
  int m = 0;
  for (int i = 0; i < n; ++i) {
    if (gs[i] == 0.0) {
      // An exact root at a sample: a profile of its own (cheap).
      take_root(xs[i], 0.0, xs[i], 0.0);
      continue;
    }
    if (i + 1 < n && gs[i + 1] != 0.0 && (gs[i] < 0.0) != (gs[i + 1] < 0.0)) {
      items[m++] = {bound(i), i, 0};
    }
    // A dip towards zero between samples (same sign on both sides) may hide two roots.
    if (i > 0 && i + 1 < n) {
      const double s = gs[i] > 0.0 ? 1.0 : -1.0;
      if (s * gs[i - 1] > 0.0 && s * gs[i + 1] > 0.0 && s * gs[i] < s * gs[i - 1] &&
          s * gs[i] <= s * gs[i + 1]) {
        items[m++] = {std::min(bound(i - 1), bound(i)), i, 1};
      }
    }
  }
  std::sort(items, items + m, [](const Item& a, const Item& b) { return a.lb < b.lb; });
  for (int k = 0; k < m; ++k) {
    const Item& it = items[k];
    if (!(it.lb < best_t)) {
      break;  // sorted: no later item can beat the best either
    }
    const int i = it.i;
    if (it.kind == 0) {
      if (gs[i] < 0.0) {
        take_root(xs[i], gs[i], xs[i + 1], gs[i + 1]);
      } else {
        take_root(xs[i + 1], gs[i + 1], xs[i], gs[i]);
      }
      continue;
    }
    // Dip: minimise |g| (the same assumption of one extremum in the dip as the golden section
    // below); refine both sides if it crosses.
    const double s = gs[i] > 0.0 ? 1.0 : -1.0;
    double xn = 0.0;
    double fn = 0.0;
    const int decided = dip_newton(i, s, xn, fn);
    if (decided == 1) {
      continue;  // stays away from zero
    }
    if (decided == 2) {
      // fn = s g(xn) <= 0: g changes sign on either side of xn.
      const double gx = s * fn;
      if (gx == 0.0) {
        take_root(xn, 0.0, xn, 0.0);
      } else if (gx > 0.0) {
        take_root(xs[i - 1], gs[i - 1], xn, gx);
        take_root(xs[i + 1], gs[i + 1], xn, gx);
      } else {
        take_root(xn, gx, xs[i - 1], gs[i - 1]);
        take_root(xn, gx, xs[i + 1], gs[i + 1]);
      }
      continue;
    }
    constexpr double kGolden = 0.6180339887498949;
    double a = xs[i - 1];
    double b = xs[i + 1];
    double x1 = b - kGolden * (b - a);
    double x2 = a + kGolden * (b - a);
    double f1 = s * g_of(x1);
    double f2 = s * g_of(x2);
    double f_best = std::min(f1, f2);
    for (int iter = 0; iter < 60 && f1 > 0.0 && f2 > 0.0; ++iter) {
      // Near a smooth minimum each step lowers |g| by a shrinking amount (the bracket narrows by
      // 0.618, the excess over the minimum by about 0.382): once a step gains less than a fifth
      // of what is left, what all later steps can still gain is far from reaching zero.
      const double f_now = std::min(f1, f2);
      if (iter >= 6 && f_best - f_now < 0.2 * f_now && f_now < f_best) {
        break;
      }
      f_best = std::min(f_best, f_now);
      if (f1 < f2) {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - kGolden * (b - a);
        f1 = s * g_of(x1);
      } else {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + kGolden * (b - a);
        f2 = s * g_of(x2);
      }
    }
    const double xm = f1 <= f2 ? x1 : x2;
    const double gm = s * std::min(f1, f2);
    if (!(s * gm <= 0.0)) {
      continue;
    }
    if (gm == 0.0) {
      take_root(xm, 0.0, xm, 0.0);
      continue;
    }
    // gm has the opposite sign of g at the samples on both sides.
    if (gm < 0.0) {
      take_root(xm, gm, xs[i - 1], gs[i - 1]);
      take_root(xm, gm, xs[i + 1], gs[i + 1]);
    } else {
      take_root(xs[i - 1], gs[i - 1], xm, gm);
      take_root(xs[i + 1], gs[i + 1], xm, gm);
    }
  }
  if (best_t == std::numeric_limits<double>::infinity()) {
    // No profile (within `range`, if given). Without a range g(-vmax) <= 0 <= g(vmax) holds for a
    // valid start, so a root exists; the caller checks `found`.
    c = candidate(limits, start, distance, 0.0);
    cruise = 0.0;
    found = false;
    return 0.0;
  }
  found = true;
  cruise = best_cruise;
  return best_vp;
}

/// The fastest profile of the family, within `range` if given: the unconstrained fastest is
/// searched first and, when it stays inside (the common case), is also the fastest inside; only
/// otherwise is every candidate checked against the range.
double fastest_peak(const AxisLimits& limits, const AxisState& start, double distance, Candidate& c,
                    Piece& lead, double& cruise, bool& found,
                    const AxisRange* range = nullptr) noexcept {
  const double vp = search_peak(limits, start, distance, c, lead, cruise, found, nullptr);
  if (range == nullptr || (found && inside(c, cruise, start, distance, *range, lead))) {
    return vp;
  }
  return search_peak(limits, start, distance, c, lead, cruise, found, range);
}

}  // namespace

namespace {

/// Time to accelerate from rest to velocity w > 0 (with a = 0 at w), closed form.
double rest_ramp_time(double w, const AxisLimits& l) noexcept {
  return w >= l.acceleration * l.acceleration / l.jerk
             ? w / l.acceleration + l.acceleration / l.jerk
             : 2.0 * std::sqrt(w / l.jerk);
}

/// Peak velocity w in (d / T, w_fast] of the rest-to-rest move over d > 0 that lasts T, closed
/// form: time(w) = d / w + ramp(w) falls with w up to w_fast. Where the ramps reach the
/// acceleration limit, T = d / w + w / a + a / j, a quadratic whose smaller root is taken;
/// otherwise T = d / w + 2 sqrt(w / j), a cubic in u = sqrt(w) solved by Newton steps from the
/// right of the root (f(u) = 2 u^3 / sqrt(j) - T u^2 + d falls there). The result is within a
/// few ulps of the root; the caller checks it (time <= T) and falls back to a bracketed search.
/// 0 where none is found.
double rest_peak_for_time(double d, double T, double w_fast, const AxisLimits& l) noexcept {
  const double a = l.acceleration;
  const double j = l.jerk;
  const double w_full = a * a / j;  // ramps at and above this peak reach a
  const double b = T - a / j;
  const double disc = b * b - 4.0 * d / a;
  if (b > 0.0 && disc >= 0.0) {
    const double w = 2.0 * d / (b + std::sqrt(disc));  // the smaller root, without cancellation
    if (w >= w_full) {
      return w <= w_fast ? w : 0.0;
    }
  }
  const double sj = std::sqrt(j);
  // Start at the largest peak of this regime (the root lies below it, time(u) <= T there).
  double u = std::sqrt(std::min(w_fast, w_full));
  for (int k = 0; k < 40; ++k) {
    const double f = 2.0 * u * u * u / sj - T * u * u + d;
    const double df = 6.0 * u * u / sj - 2.0 * T * u;
    if (!(df < 0.0)) {
      return 0.0;
    }
    const double step = f / df;
    u -= step;
    if (!(u > 0.0)) {
      return 0.0;
    }
    if (std::fabs(step) <= 1e-16 * u) {
      break;
    }
  }
  const double w = u * u;
  return w <= w_fast ? w : 0.0;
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

namespace {

/// Total time of the candidate through vp (vp != 0) with the cruise covering the residual;
/// negative when the cruise would have to run backwards.
double candidate_time(const AxisLimits& l, const AxisState& s, double distance, double vp,
                      Eval& e) noexcept {
  e = evaluate(l, s, distance, vp);
  const double cruise = e.residual / vp;
  if (cruise < -1e-12) {
    return -1.0;
  }
  return e.t_up + e.t_down + std::max(0.0, cruise);
}

/// Searches vp in the open interval between 0 and `edge` (same sign) for total time T.
bool timed_on_branch(const AxisLimits& l, const AxisState& start, double target, double T,
                     double edge, AxisProfile& out) noexcept {
  const double distance = target - start.p;
  Eval c;
  const double t_edge = candidate_time(l, start, distance, edge, c);
  if (t_edge < 0.0 || t_edge > T * (1.0 + 1e-12)) {
    return false;
  }
  const double near_zero = edge * 1e-13;
  const double t_zero = candidate_time(l, start, distance, near_zero, c);
  if (t_zero >= 0.0 && t_zero < T) {
    return false;
  }
  // h(vp) = |vp| (T - time(vp)) = |vp| (T - up - down) - sign(vp) residual: the sign of
  // T - time(vp) without its pole at vp = 0 (the cruise residual / vp), so the secant steps
  // converge in a few evaluations. Negative near zero (too slow), >= 0 at the edge.
  const double sgn = edge > 0.0 ? 1.0 : -1.0;
  double neg = near_zero;
  double f_neg = std::fabs(near_zero) * (T - c.t_up - c.t_down) - sgn * c.residual;
  double pos = edge;
  double f_pos = std::fabs(edge) * (T - t_edge);
  if (f_neg >= 0.0) {
    return false;
  }
  if (f_pos > 0.0) {
    // A duration within about 1e-12 T is exact enough (the check below allows 1e-9 T).
    // h' = sgn (T - up - down) - |vp| (up + down)' - sgn residual'.
    auto hd = [&](double vp, double& f, double& df) {
      const EvalD e = evaluate_d(l, start, distance, vp);
      const double rest = T - e.e.t_up - e.e.t_down;
      f = std::fabs(vp) * rest - sgn * e.e.residual;
      df = sgn * rest - std::fabs(vp) * e.d_time - sgn * e.d_residual;
    };
    narrow_newton(hd, neg, f_neg, pos, f_pos, 1e-12 * T * std::fabs(edge) * 1e-3);
  }
  // The root side with time <= T keeps the cruise non-negative; take it (the axis is at most a
  // rounding error early and then rests).
  const double vp = pos;
  const Candidate cc = candidate(l, start, distance, vp);
  build(start, target, cc, std::max(0.0, cc.residual / vp), vp, out);
  // The search can end on a jump of the time (where the cruise would turn negative) instead of a
  // root: only a profile of the asked duration counts (`out` is scratch otherwise).
  return std::fabs(out.duration_s() - T) <= 1e-9 * T + 1e-12;
}

/// The first no-cruise root on the side `side` of zero, scanning outward from zero (between 0
/// and that root the cruise covers what remains at the sign of vp); +-vmax when none is found.
double first_root(const AxisLimits& limits, const AxisState& start, double distance,
                  double side) noexcept {
  // Samples outward from zero: finely up to v_stop where it lies on this side (the excess there
  // is a hump that can cross zero twice within a small interval), then on to vmax.
  const double vmax = limits.velocity;
  const double v_stop =
      std::clamp(start.v + start.a * std::fabs(start.a) / (2.0 * limits.jerk), -vmax, vmax);
  const double inner = side * v_stop > 0.0 ? std::fabs(v_stop) : 0.0;
  constexpr int kInner = 24;
  constexpr int kOuter = 16;
  double edge = side * vmax;
  double prev = side * vmax * 1e-9;
  double r_prev = evaluate(limits, start, distance, prev).residual;
  for (int k = 1; k <= kInner + kOuter; ++k) {
    const double m =
        k <= kInner ? inner * k / kInner : inner + (vmax - inner) * (k - kInner) / double(kOuter);
    if (!(m > std::fabs(prev))) {
      continue;
    }
    const double x = side * m;
    const double r = evaluate(limits, start, distance, x).residual;
    if (side * r < 0.0 && side * r_prev >= 0.0) {
      // The first root: residual changes from the sign of `side` to the other.
      double neg = side > 0.0 ? prev : x;
      double f_neg = -(side > 0.0 ? r_prev : r);
      double pos = side > 0.0 ? x : prev;
      double f_pos = -(side > 0.0 ? r : r_prev);
      if (f_neg < 0.0 && f_pos > 0.0) {
        auto f = [&](double v) { return -evaluate(limits, start, distance, v).residual; };
        narrow(f, neg, f_neg, pos, f_pos);
      }
      // The bracket end whose residual has the sign of `side` (cruise >= 0).
      edge = side > 0.0 ? neg : pos;
      break;
    }
    prev = x;
    r_prev = r;
  }
  return edge;
}

/// The first no-cruise root on the side of zero that has the sign of what remains after braking
/// to v = 0 (there the time grows without bound as vp -> 0); 0 when nothing remains.
double other_branch_edge(const AxisLimits& limits, const AxisState& start,
                         double distance) noexcept {
  const double rest = evaluate(limits, start, distance, 0.0).residual;
  if (rest == 0.0) {
    return 0.0;
  }
  return first_root(limits, start, distance, rest > 0.0 ? 1.0 : -1.0);
}

/// Family profile from a moving start (or rest) stretched to T, given the fastest peak velocity
/// vp_fast of the same move: lower the peak from vp_fast towards zero; where that side cannot
/// reach T, the other side of zero (the sign of what remains after braking to v = 0), whose time
/// grows without bound as vp -> 0, from its first no-cruise root on.
bool timed_family(const AxisLimits& limits, const AxisState& start, double target, double T,
                  double vp_fast, AxisProfile& out) noexcept {
  const double distance = target - start.p;
  if (start.v == 0.0 && start.a == 0.0) {
    if (distance == 0.0) {
      out.set_rest(target);
      return true;
    }
    // From rest: time(w) = d / w + ramp(w), decreasing in w; search on that closed form.
    const double d = std::fabs(distance);
    const double w_fast = rest_fastest_peak(d, limits);
    double pos = w_fast;
    double f_pos = T - (d / w_fast + rest_ramp_time(w_fast, limits));
    if (f_pos < -1e-12 * T) {
      return false;
    }
    if (f_pos > 0.0) {
      auto h = [&](double w) { return T - (d / w + rest_ramp_time(w, limits)); };
      double w = rest_peak_for_time(d, T, w_fast, limits);
      // A root a rounding error late: the next doubles above it are on time (time falls in w).
      for (int k = 0; k < 4 && w > 0.0 && w < w_fast && h(w) < 0.0; ++k) {
        w = std::nextafter(w, w_fast);
      }
      if (w > 0.0 && h(w) >= 0.0) {
        pos = w;
      } else {
        double neg = d / T;
        double f_neg = -rest_ramp_time(neg, limits);
        narrow(h, neg, f_neg, pos, f_pos);
      }
    }
    const double vp = std::copysign(pos, distance);
    const Candidate c = candidate(limits, start, distance, vp);
    build(start, target, c, std::max(0.0, c.residual / vp), vp, out);
    return true;
  }
  if (vp_fast != 0.0 && timed_on_branch(limits, start, target, T, vp_fast, out)) {
    return true;
  }
  // Between 0 and vp_fast the no-cruise excess can dip below zero (a start that brakes towards
  // vp: a hump of infeasible peaks); long durations are then reached only below its first root.
  const double edge = other_branch_edge(limits, start, distance);
  if (edge != 0.0 && timed_on_branch(limits, start, target, T, edge, out)) {
    return true;
  }
  if (vp_fast == 0.0) {
    return false;
  }
  const double near = first_root(limits, start, distance, vp_fast > 0.0 ? 1.0 : -1.0);
  return near != vp_fast && near != edge && timed_on_branch(limits, start, target, T, near, out);
}

/// Hardest brake of a moving axis to v = 0 (jerk against the motion to the acceleration limit,
/// then hold it): the least room any trajectory needs. Pieces into `out` (after out.reset), the
/// state where v = 0 into `resume`, the duration returned.
double hardest_brake(const AxisLimits& l, const AxisState& s, AxisProfile& out,
                     AxisState& resume) noexcept {
  const double dir = s.v != 0.0 ? (s.v > 0.0 ? 1.0 : -1.0) : (s.a > 0.0 ? 1.0 : -1.0);
  const double v = dir * s.v;  // >= 0
  const double a = dir * s.a;
  const double t1 = std::max(0.0, (a + l.acceleration) / l.jerk);
  const double t_zero = (a + std::sqrt(std::max(0.0, a * a + 2.0 * l.jerk * v))) / l.jerk;
  out.reset(s);
  if (t_zero <= t1) {
    out.push(t_zero, -dir * l.jerk);
  } else {
    out.push(t1, -dir * l.jerk);
    const double v1 = v + a * t1 - 0.5 * l.jerk * t1 * t1;
    out.push(std::max(0.0, v1) / l.acceleration, 0.0);
  }
  resume = out.end();
  resume.v = 0.0;  // exactly, by construction
  return out.duration_s();
}

/// Appends the family profile through peak vp (cruise cruise_s) from the end of `out` to target.
void append_family(const Piece& lead, const Candidate& c, double cruise_s, double target,
                   AxisProfile& out) noexcept {
  out.push(lead.t, lead.j);
  for (const Piece& piece : c.up.pieces) {
    out.push(piece.t, piece.j);
  }
  out.push(cruise_s, 0.0);
  for (const Piece& piece : c.down.pieces) {
    out.push(piece.t, piece.j);
  }
  out.finish({target, 0.0, 0.0});
}

bool within(const AxisProfile& p, const AxisRange& range) noexcept {
  double lo = 0.0;
  double hi = 0.0;
  p.position_range(lo, hi);
  return lo >= range.lower - kRangeTolerance && hi <= range.upper + kRangeTolerance;
}

bool bounded(const AxisRange& range) noexcept {
  return std::isfinite(range.lower) || std::isfinite(range.upper);
}

}  // namespace

ScurveStatus plan_axis_move(const AxisLimits& limits, const AxisState& start, double target,
                            const AxisRange& range, AxisMove& out) noexcept {
  if (!valid_limits(limits) || !finite_state(start) || !std::isfinite(target) ||
      std::isnan(range.lower) || std::isnan(range.upper)) {
    return ScurveStatus::invalid_input;
  }
  out.limits = limits;
  out.start = start;
  out.target = target;
  out.range = range;
  out.brake_s = 0.0;
  out.resume = start;
  out.peak_velocity = 0.0;
  const bool is_bounded = bounded(range);
  const double distance = target - start.p;
  if (start.v == 0.0 && start.a == 0.0) {
    // From rest the move is monotone: inside the range exactly when both ends are.
    if (is_bounded && (std::min(start.p, target) < range.lower - kRangeTolerance ||
                       std::max(start.p, target) > range.upper + kRangeTolerance)) {
      return ScurveStatus::out_of_range;
    }
    if (distance == 0.0) {
      out.fastest.set_rest(target);
      return ScurveStatus::ok;
    }
    // The peak velocity has a closed form; no search needed.
    const double vp = std::copysign(rest_fastest_peak(std::fabs(distance), limits), distance);
    const Candidate c = candidate(limits, start, distance, vp);
    build(start, target, c, std::max(0.0, c.residual / vp), vp, out.fastest);
    out.peak_velocity = vp;
    return ScurveStatus::ok;
  }
  // fastest_peak, with the profile built once: the unconstrained fastest, which is also the
  // fastest inside the range when it stays inside (the common case); otherwise every candidate
  // is checked against the range.
  Candidate c;
  Piece lead;
  double cruise = 0.0;
  bool found = false;
  double vp = search_peak(limits, start, distance, c, lead, cruise, found, nullptr);
  if (found) {
    build_move(start, target, lead, c, cruise, vp, out.fastest);
    if (!is_bounded || within(out.fastest, range)) {
      out.peak_velocity = vp;
      return ScurveStatus::ok;
    }
  }
  if (is_bounded) {
    vp = search_peak(limits, start, distance, c, lead, cruise, found, &range);
    if (found) {
      build_move(start, target, lead, c, cruise, vp, out.fastest);
      out.peak_velocity = vp;
      return ScurveStatus::ok;
    }
  }
  if (!is_bounded) {
    return ScurveStatus::infeasible;
  }
  // No profile of the family stays inside: brake as hard as the limits allow first (the least
  // room any trajectory needs; beyond the range nothing reaches the target inside it), then the
  // fastest family profile from where the axis stands still.
  AxisState resume;
  const double brake_s = hardest_brake(limits, start, out.fastest, resume);
  if (resume.p < range.lower - kRangeTolerance || resume.p > range.upper + kRangeTolerance) {
    return ScurveStatus::out_of_range;
  }
  const double rest_distance = target - resume.p;
  const double vp2 = fastest_peak(limits, resume, rest_distance, c, lead, cruise, found, &range);
  if (!found) {
    return ScurveStatus::out_of_range;
  }
  append_family(lead, c, cruise, target, out.fastest);
  if (!within(out.fastest, range)) {
    return ScurveStatus::out_of_range;
  }
  out.brake_s = brake_s;
  out.resume = resume;
  out.peak_velocity = vp2;
  return ScurveStatus::ok;
}

ScurveStatus plan_axis_fastest(const AxisLimits& limits, const AxisState& start, double target,
                               AxisProfile& out) noexcept {
  return plan_axis_fastest(limits, start, target, AxisRange{}, out);
}

ScurveStatus plan_axis_fastest(const AxisLimits& limits, const AxisState& start, double target,
                               const AxisRange& range, AxisProfile& out) noexcept {
  AxisMove move;
  const ScurveStatus status = plan_axis_move(limits, start, target, range, move);
  if (status == ScurveStatus::ok) {
    out = move.fastest;
  }
  return status;
}

namespace {

/// Peak velocity of the fastest family profile from where the hardest brake of `move` ends.
double brake_first_peak(const AxisMove& move, const AxisState& resume) noexcept {
  if (move.brake_s > 0.0) {
    return move.peak_velocity;
  }
  Candidate c;
  Piece lead;
  double cruise = 0.0;
  bool found = false;
  const double vp =
      fastest_peak(move.limits, resume, move.target - resume.p, c, lead, cruise, found);
  return found ? vp : 0.0;
}

/// `move` stretched to T as its hardest brake followed by a stretched family profile.
bool timed_brake_first(const AxisMove& move, double T, AxisProfile& out) noexcept {
  AxisState resume;
  const double brake_s = hardest_brake(move.limits, move.start, out, resume);
  if (!(T > brake_s)) {
    return false;
  }
  AxisProfile rest;
  if (!timed_family(move.limits, resume, move.target, T - brake_s, brake_first_peak(move, resume),
                    rest)) {
    return false;
  }
  for (int i = 0; i < rest.segment_count(); ++i) {
    out.push(rest.segment(i).duration_s, rest.segment(i).jerk);
  }
  out.finish({move.target, 0.0, 0.0});
  return true;
}

/// A moving start stretched to T by braking at a lower, held acceleration (the shape Ruckig's
/// time-synchronised step takes where the peak-velocity family has a gap above a braking start's
/// fastest profile): in the frame where the axis moves up (u = +1), jerk -j for t1 (clipped at
/// -a_max and held), jerk +j to a plateau a_p in [a1, 0), hold, jerk +j to rest. For a given t1
/// the plateau follows from T in closed form (the velocity left after a ramp straight to zero,
/// v1 - a1^2 / 2j, is braked off at |a_p| in the remaining time); the end position is then a
/// function of t1 alone, whose sign changes are found on samples and refined. Both frames tried.
bool timed_plateau(const AxisLimits& l, const AxisState& start, double target, double T,
                   AxisProfile& out) noexcept {
  const double J = l.jerk;
  const double A = l.acceleration;
  for (const double u : {1.0, -1.0}) {
    const double v0 = u * start.v;
    const double a0 = u * start.a;
    const double t_sat = (a0 + A) / J;          // a reaches -A
    const double t_lo = std::max(0.0, a0 / J);  // a1 <= 0 from here on
    // State after t1 (frame u) and the end position offset; false where the shape does not
    // exist for T.
    auto shape = [&](double t1, double& a1, double& v1, double& p1, double& ap) {
      const double tj = std::min(t1, t_sat);
      a1 = a0 - J * tj;
      v1 = v0 + tj * (a0 - 0.5 * J * tj);
      p1 = tj * (v0 + tj * (0.5 * a0 - tj * (J / 6.0)));
      if (t1 > t_sat) {
        const double th = t1 - t_sat;
        a1 = -A;
        p1 += th * (v1 - 0.5 * A * th);
        v1 -= A * th;
      }
      const double v_rest = v1 - 0.5 * a1 * a1 / J;
      const double left = T - t1 + a1 / J;  // T - t1 - |a1| / j
      if (!(v_rest >= 0.0 && left > 0.0 && a1 <= 0.0)) {
        return false;
      }
      ap = -v_rest / left;
      return ap >= a1 && ap < 0.0;
    };
    auto end_excess = [&](double t1, bool& ok) {
      double a1 = 0.0;
      double v1 = 0.0;
      double p1 = 0.0;
      double ap = 0.0;
      ok = shape(t1, a1, v1, p1, ap);
      if (!ok) {
        return 0.0;
      }
      // Jerk +j from a1 to ap, hold at ap, jerk +j from ap to 0.
      const double t2 = (ap - a1) / J;
      const double p2 = p1 + t2 * (v1 + t2 * (0.5 * a1 + t2 * (J / 6.0)));
      const double v2 = v1 + t2 * (a1 + 0.5 * J * t2);
      const double t4 = -ap / J;
      const double th = T - t1 - t2 - t4;
      const double p3 = p2 + th * (v2 + 0.5 * ap * th);
      const double v3 = v2 + ap * th;
      const double p4 = p3 + t4 * (v3 + t4 * (0.5 * ap + t4 * (J / 6.0)));
      return p4 - u * (target - start.p);
    };
    const double t_hi = std::min(T, t_sat + std::max(0.0, v0) / A + A / J);
    if (!(t_hi > t_lo)) {
      continue;
    }
    constexpr int kSamples = 24;
    double x_prev = 0.0;
    double f_prev = 0.0;
    bool have = false;
    for (int k = 0; k <= kSamples; ++k) {
      const double x = t_lo + (t_hi - t_lo) * k / kSamples;
      bool ok = false;
      const double f = end_excess(x, ok);
      if (!ok) {
        have = false;
        continue;
      }
      if (have && (f <= 0.0) != (f_prev <= 0.0)) {
        double neg = f_prev < f ? x_prev : x;
        double f_neg = std::min(f_prev, f);
        double pos = f_prev < f ? x : x_prev;
        double f_pos = std::max(f_prev, f);
        if (f_neg < 0.0 && f_pos > 0.0) {
          narrow(
              [&](double t) {
                bool okk = false;
                const double r = end_excess(t, okk);
                return okk ? r : (t < 0.5 * (neg + pos) ? f_neg : f_pos);
              },
              neg, f_neg, pos, f_pos);
        }
        const double t1 = std::fabs(f_neg) < std::fabs(f_pos) ? neg : pos;
        double a1 = 0.0;
        double v1 = 0.0;
        double p1 = 0.0;
        double ap = 0.0;
        if (!shape(t1, a1, v1, p1, ap)) {
          return false;
        }
        const double tj = std::min(t1, t_sat);
        const double t2 = (ap - a1) / J;
        const double t4 = -ap / J;
        out.reset(start);
        out.push(tj, -u * J);
        out.push(t1 - tj, 0.0);
        out.push(t2, u * J);
        out.push(T - t1 - t2 - t4, 0.0);
        out.push(t4, u * J);
        const AxisState e = out.end();
        const double tol = 1e-7 * (1.0 + std::fabs(target - start.p));
        if (std::fabs(e.p - target) > tol || std::fabs(e.v) > 1e-7 * l.velocity ||
            std::fabs(out.duration_s() - T) > 1e-9 * T + 1e-12) {
          return false;
        }
        out.finish({target, 0.0, 0.0});
        return true;
      }
      have = true;
      x_prev = x;
      f_prev = f;
    }
  }
  return false;
}

/// The other order of timed_plateau: glide at a held weak deceleration a_g first, then the
/// fastest stop (jerk -j, hold at -a_max where needed, jerk +j), in the frame where the axis
/// moves up: jerk from a0 to a_g, hold th1, stop. For a given a_g the hold follows from T in
/// closed form (the stop's time is linear in the velocity where it holds at the limit, a root
/// of a quadratic in its peak acceleration otherwise); the end position is a function of a_g
/// alone, whose sign changes in (-a_max, 0) are found on samples and refined.
bool timed_glide(const AxisLimits& l, const AxisState& start, double target, double T,
                 AxisProfile& out) noexcept {
  const double J = l.jerk;
  const double A = l.acceleration;
  for (const double u : {1.0, -1.0}) {
    const double v0 = u * start.v;
    const double a0 = u * start.a;
    const double dist = u * (target - start.p);
    // Arcs for a glide at ag; false where the shape does not last exactly T.
    struct Shape {
      double ta, ja, th1, tb, thb, tc, p_end;
    };
    auto shape = [&](double ag, Shape& sh) {
      sh.ta = std::fabs(ag - a0) / J;
      sh.ja = ag >= a0 ? J : -J;
      const double p1 = sh.ta * (v0 + sh.ta * (0.5 * a0 + sh.ta * (sh.ja / 6.0)));
      const double v1 = v0 + sh.ta * (0.5 * (a0 + ag));
      const double g = -ag;           // > 0
      const double rest = T - sh.ta;  // th1 + stop time
      // Stop from (w, ag) at its limit hold: time (A - g) / J + (w - (2A^2 - g^2) / 2J) / A + A /
      // J. th1 = (v1 - w) / g. Linear in w.
      double w = 0.0;
      {
        const double c0 = (A - g) / J + A / J - (2.0 * A * A - g * g) / (2.0 * J * A);
        // rest = (v1 - w) / g + c0 + w / A  ->  w (1/A - 1/g) = rest - c0 - v1 / g
        const double k = 1.0 / A - 1.0 / g;
        w = k != 0.0 ? (rest - c0 - v1 / g) / k : -1.0;
        const double p2 = (g * g + 2.0 * J * w) / 2.0;
        if (!(w >= 0.0 && p2 >= A * A)) {
          // No hold: stop time (2y - g) / J with y^2 = (g^2 + 2 J w) / 2, w = (2y^2 - g^2) / 2J:
          // rest = (v1 - w) / g + (2y - g) / J, a quadratic in y; the larger root (y >= g).
          const double qa = -1.0 / (J * g);
          const double qb = 2.0 / J;
          const double qc = v1 / g - g / (2.0 * J) - rest;
          const double disc = qb * qb - 4.0 * qa * qc;
          if (disc < 0.0) {
            return false;
          }
          const double r = std::sqrt(disc);
          const double y1 = (-qb + r) / (2.0 * qa);
          const double y2 = (-qb - r) / (2.0 * qa);
          double y = -1.0;
          for (const double c : {y1, y2}) {
            if (c >= g && c <= A && (y < 0.0 || c < y)) {
              const double wc = (2.0 * c * c - g * g) / (2.0 * J);
              if (wc <= v1 + 1e-12) {
                y = c;
              }
            }
          }
          if (y < 0.0) {
            return false;
          }
          w = (2.0 * y * y - g * g) / (2.0 * J);
          sh.tb = (y - g) / J;
          sh.thb = 0.0;
          sh.tc = y / J;
        } else {
          sh.tb = (A - g) / J;
          sh.thb = (w - (2.0 * A * A - g * g) / (2.0 * J)) / A;
          sh.tc = A / J;
        }
      }
      sh.th1 = (v1 - w) / g;
      if (!(sh.th1 >= 0.0 && sh.thb >= 0.0)) {
        return false;
      }
      // Integrate: hold at ag, jerk -J for tb, hold at -peak, jerk +J for tc.
      AxisState x{p1, v1, ag};
      x = integrate(x, 0.0, sh.th1);
      x = integrate(x, -J, sh.tb);
      x = integrate(x, 0.0, sh.thb);
      x = integrate(x, J, sh.tc);
      sh.p_end = x.p - dist;
      return true;
    };
    constexpr int kSamples = 24;
    double x_prev = 0.0;
    double f_prev = 0.0;
    bool have = false;
    for (int k = 1; k < kSamples; ++k) {
      const double ag = -A * k / kSamples;
      Shape sh{};
      if (!shape(ag, sh)) {
        have = false;
        continue;
      }
      const double f = sh.p_end;
      if (have && (f <= 0.0) != (f_prev <= 0.0)) {
        double neg = f_prev < f ? x_prev : ag;
        double f_neg = std::min(f_prev, f);
        double pos = f_prev < f ? ag : x_prev;
        double f_pos = std::max(f_prev, f);
        if (f_neg < 0.0 && f_pos > 0.0) {
          narrow(
              [&](double x) {
                Shape s2{};
                return shape(x, s2) ? s2.p_end : (x < 0.5 * (neg + pos) ? f_neg : f_pos);
              },
              neg, f_neg, pos, f_pos);
        }
        const double ag_root = std::fabs(f_neg) < std::fabs(f_pos) ? neg : pos;
        if (!shape(ag_root, sh)) {
          return false;
        }
        out.reset(start);
        out.push(sh.ta, u * sh.ja);
        out.push(sh.th1, 0.0);
        out.push(sh.tb, -u * J);
        out.push(sh.thb, 0.0);
        out.push(sh.tc, u * J);
        const AxisState e = out.end();
        const double tol = 1e-7 * (1.0 + std::fabs(target - start.p));
        if (std::fabs(e.p - target) > tol || std::fabs(e.v) > 1e-7 * l.velocity ||
            std::fabs(e.a) > 1e-7 * A || std::fabs(out.duration_s() - T) > 1e-9 * T + 1e-12) {
          return false;
        }
        out.finish({target, 0.0, 0.0});
        return true;
      }
      have = true;
      x_prev = ag;
      f_prev = f;
    }
  }
  return false;
}

}  // namespace

ScurveStatus plan_axis_timed(const AxisMove& move, double duration_s, AxisProfile& out) noexcept {
  if (!std::isfinite(duration_s)) {
    return ScurveStatus::invalid_input;
  }
  const double t_fast = move.fastest.duration_s();
  if (duration_s < t_fast * (1.0 - 1e-12) - 1e-15) {
    return ScurveStatus::infeasible;
  }
  if (duration_s <= t_fast * (1.0 + 1e-12)) {
    out = move.fastest;
    return ScurveStatus::ok;
  }
  const bool is_bounded = bounded(move.range);
  // The family stretched from the start; where that leaves the range (a lower peak brakes less
  // hard on the way to it), the hardest brake first and the family stretched from there. Built
  // in `out` directly (no copy on the cycle); on failure `out` is left as `move.fastest`.
  if (move.brake_s == 0.0 &&
      timed_family(move.limits, move.start, move.target, duration_s, move.peak_velocity, out) &&
      (!is_bounded || within(out, move.range))) {
    return ScurveStatus::ok;
  }
  const bool moving = move.start.v != 0.0 || move.start.a != 0.0;
  // A braking start whose family has a gap here: brake at a held lower acceleration instead.
  if (moving && move.brake_s == 0.0 &&
      timed_plateau(move.limits, move.start, move.target, duration_s, out) &&
      (!is_bounded || within(out, move.range))) {
    return ScurveStatus::ok;
  }
  if (moving && move.brake_s == 0.0 &&
      timed_glide(move.limits, move.start, move.target, duration_s, out) &&
      (!is_bounded || within(out, move.range))) {
    return ScurveStatus::ok;
  }
  if (moving && (move.brake_s > 0.0 || is_bounded) && timed_brake_first(move, duration_s, out) &&
      (!is_bounded || within(out, move.range))) {
    return ScurveStatus::ok;
  }
  out = move.fastest;
  return ScurveStatus::infeasible;
}

ScurveStatus plan_axis_timed(const AxisLimits& limits, const AxisState& start, double target,
                             double duration_s, AxisProfile& out) noexcept {
  if (!std::isfinite(duration_s)) {
    return ScurveStatus::invalid_input;
  }
  AxisMove move;
  const ScurveStatus status = plan_axis_move(limits, start, target, AxisRange{}, move);
  if (status != ScurveStatus::ok) {
    return status;
  }
  return plan_axis_timed(move, duration_s, out);
}

double axis_next_feasible_duration(const AxisMove& move, double at_least_s) noexcept {
  AxisProfile p;
  if (plan_axis_timed(move, at_least_s, p) == ScurveStatus::ok) {
    return at_least_s;
  }
  // The gap of a move that must brake exactly onto its target (or, after a brake, from where it
  // stands) ends where the other side of zero has its fastest profile: try there first.
  const AxisState& s = move.brake_s > 0.0 ? move.resume : move.start;
  double best_edge = -1.0;
  for (const double side : {1.0, -1.0}) {
    const double edge = first_root(move.limits, s, move.target - s.p, side);
    Eval c;
    const double t_edge = candidate_time(move.limits, s, move.target - s.p, edge, c);
    const double t = (t_edge + move.brake_s) * (1.0 + 1e-12);
    if (t_edge > 0.0 && t > at_least_s && (best_edge < 0.0 || t < best_edge) &&
        plan_axis_timed(move, t, p) == ScurveStatus::ok) {
      best_edge = t;
    }
  }
  if (best_edge > 0.0) {
    return best_edge;
  }
  // Where the family from the start leaves the range: the brake-first variant, from its fastest
  // duration or the end of its own gap.
  if ((move.start.v != 0.0 || move.start.a != 0.0) && bounded(move.range)) {
    AxisState resume;
    const double brake_s = hardest_brake(move.limits, move.start, p, resume);
    const double d = move.target - resume.p;
    Candidate c;
    Piece lead;
    double cruise = 0.0;
    bool found = false;
    const double vp = fastest_peak(move.limits, resume, d, c, lead, cruise, found);
    const double times[2] = {
        found ? brake_s + lead.t + c.up.duration_s + c.down.duration_s + cruise : -1.0, [&] {
          const double e = other_branch_edge(move.limits, resume, d);
          Eval ce;
          const double te = e != 0.0 ? candidate_time(move.limits, resume, d, e, ce) : -1.0;
          return te > 0.0 ? brake_s + te : -1.0;
        }()};
    (void)vp;
    double best = -1.0;
    for (const double t0 : times) {
      const double t = t0 * (1.0 + 1e-12);
      if (t0 > 0.0 && t > at_least_s && (best < 0.0 || t < best) &&
          plan_axis_timed(move, t, p) == ScurveStatus::ok) {
        best = t;
      }
    }
    if (best > 0.0) {
      return best;
    }
  }
  // Coarse scan upward (a stretched profile that leaves the range, degenerate gaps).
  double t = at_least_s;
  for (int i = 0; i < 60; ++i) {
    t = t * 1.05 + 1e-6;
    if (plan_axis_timed(move, t, p) == ScurveStatus::ok) {
      return t;
    }
  }
  return -1.0;
}

double axis_next_feasible_duration(const AxisLimits& limits, const AxisState& start, double target,
                                   double at_least_s) noexcept {
  AxisMove move;
  if (plan_axis_move(limits, start, target, AxisRange{}, move) != ScurveStatus::ok) {
    return -1.0;
  }
  return axis_next_feasible_duration(move, at_least_s);
}

}  // namespace kr210::motion
