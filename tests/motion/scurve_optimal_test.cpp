// One-axis time-optimality from moving starts. Two references: a dense scan of the peak velocity
// with its own profile construction (every jerk sign pattern of a velocity change tried, the
// fastest valid kept), and one that does not assume a peak velocity at all (issue 30): a dense
// scan of the switching times of the bang-bang jerk (see switching_time_optimum).
#include "kr210/motion/scurve.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

namespace kr210::motion {
namespace {

#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
constexpr int kOptimalCaseDivisor = 1;
#else
constexpr int kOptimalCaseDivisor = 20;
#endif

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Duration and displacement of the fastest change from (v0, a0) to (vt, 0) under |a| <= A,
/// |j| <= J: jerk s J for t1, hold at the peak acceleration for th, jerk -s J for t3, both signs s
/// tried, the peak limited to A.
struct Change {
  double t = kInf;
  double d = 0.0;
};

Change change(double v0, double a0, double vt, double A, double J) {
  Change best;
  for (const double s : {1.0, -1.0}) {
    // Peak acceleration s * p (p >= 0): dv = s * (2 p^2 - (s a0)^2) / (2 J) without a hold.
    const double sa0 = s * a0;
    const double dv = s * (vt - v0);
    const double p2 = (2.0 * J * dv + sa0 * sa0) / 2.0;
    if (p2 < 0.0) {
      continue;
    }
    double p = std::sqrt(p2);
    double th = 0.0;
    if (p > A) {
      p = A;
      th = (dv - (2.0 * A * A - sa0 * sa0) / (2.0 * J)) / A;
    }
    const double t1 = (p - sa0) / J;
    const double t3 = p / J;
    if (t1 < -1e-15 || th < -1e-15 || t3 < -1e-15) {
      continue;
    }
    // Integrate the three pieces.
    double x = 0.0;
    double v = v0;
    double a = a0;
    const double ts[3] = {std::max(0.0, t1), std::max(0.0, th), t3};
    const double js[3] = {s * J, 0.0, -s * J};
    for (int k = 0; k < 3; ++k) {
      const double t = ts[k];
      x += v * t + a * t * t / 2.0 + js[k] * t * t * t / 6.0;
      v += a * t + js[k] * t * t / 2.0;
      a += js[k] * t;
    }
    const double total = ts[0] + ts[1] + ts[2];
    if (total < best.t) {
      best = {total, x};
    }
  }
  return best;
}

/// Independent optimum of start -> rest at distance D.
double brute_force_time(const AxisLimits& l, const AxisState& s, double D) {
  auto excess = [&](double vp, double& t) {
    const Change up = change(s.v, s.a, vp, l.acceleration, l.jerk);
    const Change down = change(vp, 0.0, 0.0, l.acceleration, l.jerk);
    t = up.t + down.t;
    return up.d + down.d - D;
  };
  double best = kInf;
  for (const double vp : {l.velocity, -l.velocity}) {
    double t = 0.0;
    const double e = excess(vp, t);
    if (-e / vp >= 0.0) {
      best = std::min(best, t - e / vp);
    }
  }
  constexpr int kGrid = 6000;
  double t_prev = 0.0;
  double x_prev = -l.velocity;
  double e_prev = excess(x_prev, t_prev);
  for (int k = 1; k <= kGrid; ++k) {
    const double x = -l.velocity + 2.0 * l.velocity * k / kGrid;
    double t = 0.0;
    const double e = excess(x, t);
    if (e == 0.0) {
      best = std::min(best, t);
    } else if ((e < 0.0) != (e_prev < 0.0) && e_prev != 0.0) {
      double lo = x_prev;
      double hi = x;
      const double e_lo = e_prev;
      for (int it = 0; it < 200 && hi != lo; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (mid == lo || mid == hi) {
          break;
        }
        double tm = 0.0;
        const double em = excess(mid, tm);
        if ((em < 0.0) == (e_lo < 0.0)) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      double tr = 0.0;
      excess(0.5 * (lo + hi), tr);
      best = std::min(best, tr);
    }
    x_prev = x;
    e_prev = e;
  }
  return best;
}

struct Case {
  AxisLimits l;
  AxisState s;
  double target = 0.0;
};

/// Random moving starts within the limits (including |v_stop| <= v), targets on either side.
Case random_case(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> log_u(-1.0, 1.0);
  Case c;
  c.l = {std::pow(10.0, log_u(rng)) * 2.0, std::pow(10.0, log_u(rng)) * 6.0,
         std::pow(10.0, log_u(rng)) * 30.0};
  for (;;) {
    c.s = {u(rng), u(rng) * c.l.velocity, u(rng) * c.l.acceleration};
    const double v_stop = c.s.v + c.s.a * std::fabs(c.s.a) / (2.0 * c.l.jerk);
    if (std::fabs(v_stop) <= c.l.velocity) {
      break;
    }
  }
  // Distances from tiny to several braking distances, towards and away from the motion.
  const double scale = c.l.velocity * c.l.velocity / c.l.acceleration;
  c.target = c.s.p + u(rng) * scale * std::pow(10.0, 1.5 * log_u(rng));
  return c;
}

/// The profile keeps the limits and ends at rest on the target.
void expect_valid(const Case& c, const AxisProfile& p) {
  const double tol = 1e-9;
  for (int i = 0; i < p.segment_count(); ++i) {
    const Segment& seg = p.segment(i);
    ASSERT_LE(std::fabs(seg.jerk), c.l.jerk * (1.0 + tol));
    for (int k = 0; k <= 8; ++k) {
      const AxisState x = integrate(seg.start, seg.jerk, seg.duration_s * k / 8.0);
      ASSERT_LE(std::fabs(x.v), c.l.velocity * (1.0 + tol) + 1e-12);
      ASSERT_LE(std::fabs(x.a), c.l.acceleration * (1.0 + tol) + 1e-12);
    }
  }
  const AxisState end = p.sample(p.duration_s());
  ASSERT_EQ(end.p, c.target);
  ASSERT_EQ(end.v, 0.0);
  // The integrated end of the pieces (not just the stored end) is on the target.
  const Segment& last = p.segment(p.segment_count() - 1);
  const AxisState integrated = integrate(last.start, last.jerk, last.duration_s);
  ASSERT_NEAR(integrated.p, c.target, 1e-7 * (1.0 + std::fabs(c.target - c.s.p)));
  ASSERT_NEAR(integrated.v, 0.0, 1e-7 * c.l.velocity);
  ASSERT_NEAR(integrated.a, 0.0, 1e-7 * c.l.acceleration);
}

TEST(ScurveOptimal, MovingStartsTakeTheIndependentOptimum) {
  std::mt19937_64 rng(20261217);
  double worst = 0.0;
  int toward = 0;
  int away = 0;
  int cases = 0;
  for (int n = 0; n < 3000 / kOptimalCaseDivisor; ++n) {
    const Case c = random_case(rng);
    AxisProfile p;
    ASSERT_EQ(plan_axis_fastest(c.l, c.s, c.target, p), ScurveStatus::ok);
    ASSERT_NO_FATAL_FAILURE(expect_valid(c, p));
    const double optimum = brute_force_time(c.l, c.s, c.target - c.s.p);
    ASSERT_LT(optimum, kInf);
    const double ratio = p.duration_s() / optimum;
    worst = std::max(worst, ratio);
    ASSERT_LE(ratio, 1.0 + 1e-9) << "v " << c.l.velocity << " a " << c.l.acceleration << " j "
                                 << c.l.jerk << " start (" << c.s.p << ", " << c.s.v << ", "
                                 << c.s.a << ") target " << c.target << ": " << p.duration_s()
                                 << " s, optimum " << optimum << " s";
    ((c.target - c.s.p) * c.s.v > 0.0 ? toward : away) += 1;
    ++cases;
  }
  // Both directions of the start velocity (and, from the distribution, both acceleration signs)
  // are well represented.
  EXPECT_GT(toward, cases / 4);
  EXPECT_GT(away, cases / 4);
  RecordProperty("worst_ratio", std::to_string(worst));
}

// Where the old first-root search lost most: start velocity and acceleration both towards a target
// nearer than the braking distance or just beyond it (the axis overshoots, or brakes just in time):
// the no-cruise equation has several roots and the planner must take the fastest.
TEST(ScurveOptimal, StartsRushingTowardsANearTargetTakeTheFastestRoot) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int cases = 0;
  for (int n = 0; n < 2000 / kOptimalCaseDivisor; ++n) {
    Case c = random_case(rng);
    const double sign = u01(rng) < 0.5 ? 1.0 : -1.0;
    c.s.v = sign * std::fabs(c.s.v);
    c.s.a = sign * std::fabs(c.s.a);
    const double v_stop = c.s.v + c.s.a * c.s.a * sign / (2.0 * c.l.jerk);
    if (std::fabs(v_stop) > c.l.velocity) {
      continue;
    }
    AxisProfile stop;
    ASSERT_EQ(plan_axis_stop(c.l, c.s, stop), ScurveStatus::ok);
    c.target = c.s.p + (stop.end().p - c.s.p) * 2.0 * u01(rng);
    AxisProfile p;
    ASSERT_EQ(plan_axis_fastest(c.l, c.s, c.target, p), ScurveStatus::ok);
    ASSERT_NO_FATAL_FAILURE(expect_valid(c, p));
    const double optimum = brute_force_time(c.l, c.s, c.target - c.s.p);
    ASSERT_LE(p.duration_s() / optimum, 1.0 + 1e-9)
        << "start (" << c.s.v << ", " << c.s.a << ") d " << c.target - c.s.p << ": "
        << p.duration_s() << " s, optimum " << optimum << " s";
    ++cases;
  }
  EXPECT_GT(cases, 500 / kOptimalCaseDivisor);
}

// Issue 30: a reference that does not share the planner's construction (a peak velocity where the
// acceleration passes zero). By Pontryagin's principle a time-optimal jerk-limited move is
// bang-bang in the jerk, held only where the acceleration or the velocity sits at its limit; to
// rest without a cruise that is at most three jerk arcs, sigma, -sigma, sigma, with holds at +-A
// between them. Here t1, the time of the first arc (clipped at sigma A, then held), is scanned
// densely for both signs sigma; the rest (-sigma until the velocity can just be brought to 0,
// hold at -sigma A where needed, sigma back to a = 0) follows from t1 in closed form; roots of the
// end position in t1 are refined by bisection. Cruises at +-V: the same scan of the first arc to
// reach +-V with a = 0, then the cruise and the symmetric ramp to rest. The fastest valid one
// (|v| <= V throughout) is the reference.
struct Arc {
  double t;
  double j;
};

/// Integrates arcs from (0, v, a); max |v| over them (extremes where a = 0) into vmax_abs.
AxisState run_arcs(double v, double a, const Arc* arcs, int n, double& vmax_abs) {
  AxisState x{0.0, v, a};
  vmax_abs = std::fabs(v);
  for (int k = 0; k < n; ++k) {
    const Arc& arc = arcs[k];
    if (arc.j != 0.0) {
      const double tz = -x.a / arc.j;
      if (tz > 0.0 && tz < arc.t) {
        vmax_abs = std::max(vmax_abs, std::fabs(integrate(x, arc.j, tz).v));
      }
    }
    x = integrate(x, arc.j, arc.t);
    vmax_abs = std::max(vmax_abs, std::fabs(x.v));
  }
  return x;
}

/// First arc: jerk sigma J for t1 from a0, clipped at sigma A and held there.
int first_arc(double a0, double sigma, double t1, double A, double J, Arc* arcs) {
  const double t_sat = std::max(0.0, (A - sigma * a0) / J);
  if (t1 <= t_sat) {
    arcs[0] = {t1, sigma * J};
    return 1;
  }
  arcs[0] = {t_sat, sigma * J};
  arcs[1] = {t1 - t_sat, 0.0};
  return 2;
}

/// Arcs from (v, a) to (0, 0) starting with jerk -sigma J: -sigma J, hold at -sigma A if needed,
/// sigma J to a = 0. False where that shape cannot end at v = 0.
bool stop_arcs(double v, double a, double sigma, double A, double J, Arc* arcs) {
  // In the frame where the first jerk is +J: u = -sigma v, b = -sigma a, peak p >= b, p >= 0.
  const double u = -sigma * v;
  const double b = -sigma * a;
  // Without a hold: -u = (2 p^2 - b^2) / (2 J) (velocity gained up to p, then back to 0).
  const double p2 = (b * b - 2.0 * J * u) / 2.0;
  if (p2 < 0.0) {
    return false;
  }
  double p = std::sqrt(p2);
  double th = 0.0;
  if (p > A) {
    p = A;
    th = (-u - (2.0 * A * A - b * b) / (2.0 * J)) / A;
  }
  if (p < b || th < 0.0) {
    return false;
  }
  arcs[0] = {(p - b) / J, -sigma * J};
  arcs[1] = {th, 0.0};
  arcs[2] = {p / J, sigma * J};
  return true;
}

/// Time of the rest-to-rest ramp between 0 and w > 0 (textbook), and its displacement w T / 2.
double ramp_time(double w, double A, double J) {
  return w >= A * A / J ? w / A + A / J : 2.0 * std::sqrt(w / J);
}

double switching_time_optimum(const AxisLimits& l, const AxisState& s, double D, double t_cap) {
  const double V = l.velocity;
  const double A = l.acceleration;
  const double J = l.jerk;
  double best = kInf;
  constexpr int kGrid = 100;
  for (const double sigma : {1.0, -1.0}) {
    const double t_sat = std::max(0.0, (A - sigma * s.a) / J);
    // A faster profile than `t_cap` (the planner's time, a bound only) has a shorter first arc.
    const double t_hi = std::min(t_sat + 2.0 * V / A, t_cap);
    const double t_knee = std::min(t_sat, t_hi);
    auto grid = [&](int k) {
      return k <= kGrid ? t_knee * k / kGrid : t_knee + (t_hi - t_knee) * (k - kGrid) / kGrid;
    };
    // No cruise: f(t1) = end position - D over the valid t1; time t1 + stop arcs.
    auto no_cruise = [&](double t1, double& f, double& t) {
      Arc arcs[5];
      const int n = first_arc(s.a, sigma, t1, A, J, arcs);
      double vm = 0.0;
      const AxisState x1 = run_arcs(s.v, s.a, arcs, n, vm);
      if (!stop_arcs(x1.v, x1.a, sigma, A, J, arcs + n)) {
        return false;
      }
      const AxisState e = run_arcs(s.v, s.a, arcs, n + 3, vm);
      f = e.p - D;
      t = t1 + arcs[n].t + arcs[n + 1].t + arcs[n + 2].t;
      // The velocity limit is checked at the root (scanning only valid points would miss the
      // roots next to where |v| reaches V).
      if (!(vm <= V * (1.0 + 1e-9))) {
        t = kInf;
      }
      return true;
    };
    // Cruise at vt = +-V: first arc, then -sigma J straight to a = 0; g(t1) = v there - vt.
    auto to_cruise = [&](double t1, double vt, double& g, double& t, double& d) {
      Arc arcs[3];
      const int n = first_arc(s.a, sigma, t1, A, J, arcs);
      double vm = 0.0;
      const AxisState x1 = run_arcs(s.v, s.a, arcs, n, vm);
      if (sigma * x1.a < 0.0) {
        return false;
      }
      arcs[n] = {sigma * x1.a / J, -sigma * J};
      const AxisState e = run_arcs(s.v, s.a, arcs, n + 1, vm);
      g = e.v - vt;
      t = t1 + arcs[n].t;
      // The velocity limit is checked at the root (it is exactly reached there; beyond it g has
      // the other sign, so the scan must see both).
      d = vm <= V * (1.0 + 1e-9) ? e.p : kInf;
      return true;
    };
    for (int pass = 0; pass < 3; ++pass) {
      const double vt = pass == 1 ? V : -V;
      auto eval = [&](double x, double& f, double& t, double& d) {
        return pass == 0 ? no_cruise(x, f, t) : to_cruise(x, vt, f, t, d);
      };
      auto finish = [&](double tt, double dd) {
        if (pass == 0) {
          best = std::min(best, tt);  // kInf where the velocity limit is exceeded
          return;
        }
        const double w = std::fabs(vt);
        if (dd == kInf) {
          return;
        }
        const double cruise = (D - dd - 0.5 * vt * ramp_time(w, A, J)) / vt;
        if (cruise >= 0.0) {
          best = std::min(best, tt + cruise + ramp_time(w, A, J));
        }
      };
      bool have_prev = false;
      bool ok_prev = false;
      double x_prev = 0.0;
      double f_prev = 0.0;
      // Sample points in order; where the shape stops (or starts) existing between two grid
      // points, the last point where it exists is found by bisection and taken as a sample too
      // (roots lie next to that edge).
      auto sample = [&](double x, double f, double t, double d) {
        if (f == 0.0) {
          finish(t, d);
        } else if (have_prev && (f < 0.0) != (f_prev < 0.0)) {
          double lo = x_prev;
          double hi = x;
          const bool lo_neg = f_prev < 0.0;
          for (int it = 0; it < 100; ++it) {
            const double mid = 0.5 * (lo + hi);
            if (mid == lo || mid == hi) {
              break;
            }
            double fm = 0.0;
            double tm = 0.0;
            double dm = 0.0;
            if (!eval(mid, fm, tm, dm)) {
              break;
            }
            ((fm < 0.0) == lo_neg ? lo : hi) = mid;
          }
          double fr = 0.0;
          double tr = 0.0;
          double dr = 0.0;
          if (eval(hi, fr, tr, dr)) {
            finish(tr, dr);
          }
          if (eval(lo, fr, tr, dr)) {
            finish(tr, dr);
          }
        }
        have_prev = true;
        x_prev = x;
        f_prev = f;
      };
      for (int k = 0; k <= 2 * kGrid; ++k) {
        const double x = grid(k);
        double f = 0.0;
        double t = 0.0;
        double d = 0.0;
        const bool ok = eval(x, f, t, d);
        if (k > 0 && ok != ok_prev) {
          // The edge of existence between x_edge_ok (exists) and x_edge_no.
          double in = ok ? x : grid(k - 1);
          double out = ok ? grid(k - 1) : x;
          for (int it = 0; it < 60; ++it) {
            const double mid = 0.5 * (in + out);
            double fm = 0.0;
            double tm = 0.0;
            double dm = 0.0;
            (eval(mid, fm, tm, dm) ? in : out) = mid;
          }
          double fe = 0.0;
          double te = 0.0;
          double de = 0.0;
          if (eval(in, fe, te, de)) {
            sample(in, fe, te, de);
          }
        }
        ok_prev = ok;
        if (!ok) {
          have_prev = false;
          continue;
        }
        sample(x, f, t, d);
      }
    }
  }
  return best;
}

/// Whether the profile's acceleration stays on one side of zero from start to end.
bool without_zero_acceleration(const AxisProfile& p) {
  const double a0 = p.start().a;
  if (a0 == 0.0) {
    return false;
  }
  for (int i = 1; i < p.segment_count(); ++i) {
    if (p.segment(i).start.a * a0 <= 0.0) {
      return false;
    }
  }
  return true;
}

TEST(ScurveOptimal, EveryProfileFamilyAgainstSwitchingTimes) {
  std::mt19937_64 rng(30);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int n_cases = 12000 / kOptimalCaseDivisor;
  for (const bool near : {false, true}) {
    int slower = 0;
    int faster = 0;
    int no_zero = 0;
    int cases = 0;
    double worst = 0.0;
    while (cases < n_cases) {
      Case c = random_case(rng);
      if (near) {
        // Start moving (and accelerating either way) towards a target up to twice its stop.
        AxisProfile stop;
        ASSERT_EQ(plan_axis_stop(c.l, c.s, stop), ScurveStatus::ok);
        c.target = c.s.p + (stop.end().p - c.s.p) * 2.0 * u01(rng);
      }
      AxisProfile p;
      ASSERT_EQ(plan_axis_fastest(c.l, c.s, c.target, p), ScurveStatus::ok);
      ASSERT_NO_FATAL_FAILURE(expect_valid(c, p));
      const double optimum =
          switching_time_optimum(c.l, c.s, c.target - c.s.p, 1.01 * p.duration_s() + 1e-9);
      ASSERT_LT(optimum, kInf) << "v " << c.l.velocity << " a " << c.l.acceleration << " j "
                               << c.l.jerk << " start (" << c.s.p << ", " << c.s.v << ", " << c.s.a
                               << ") target " << c.target << ": " << p.duration_s();
      const double ratio = p.duration_s() / optimum;
      worst = std::max(worst, ratio);
      if (ratio > 1.001) {
        ++slower;
        ADD_FAILURE() << "v " << c.l.velocity << " a " << c.l.acceleration << " j " << c.l.jerk
                      << " start (" << c.s.p << ", " << c.s.v << ", " << c.s.a << ") target "
                      << c.target << ": " << p.duration_s() << " s, optimum " << optimum << " s";
      }
      faster += ratio < 1.0 - 1e-3 ? 1 : 0;
      no_zero += without_zero_acceleration(p) ? 1 : 0;
      ++cases;
    }
    std::printf(
        "%s axes %d: slower than the switching-time optimum by > 0.1%% %d, faster by > 0.1%% %d, "
        "worst ratio %.6f, profiles without a zero-acceleration point %d\n",
        near ? "near-target" : "random", cases, slower, faster, worst, no_zero);
    EXPECT_EQ(slower, 0);
    EXPECT_EQ(faster, 0);  // the reference finds every profile the planner does
    EXPECT_GT(no_zero, 0);
  }
}

// The example: joint 2 braking with a0 = -5.27 rad/s^2 towards a target just beyond its
// stop. Its optimum keeps a < 0 from start to finish (0.3064 s; the peak-velocity family alone
// took 0.3925 s).
TEST(ScurveOptimal, BrakingStartKeepsItsAccelerationSign) {
  const AxisLimits l{2.0071, 6.0, 30.0};
  const Case c{l, {0.0, 1.0717, -5.2718}, 0.1287};
  AxisProfile p;
  ASSERT_EQ(plan_axis_fastest(l, c.s, c.target, p), ScurveStatus::ok);
  ASSERT_NO_FATAL_FAILURE(expect_valid(c, p));
  const double optimum = switching_time_optimum(l, c.s, c.target, 1.0);
  EXPECT_NEAR(optimum, 0.3064, 5e-4);
  EXPECT_LE(p.duration_s(), optimum * (1.0 + 1e-9));
  EXPECT_TRUE(without_zero_acceleration(p));
}

}  // namespace
}  // namespace kr210::motion
