// One-axis time-optimality from moving starts, against an independent optimum: a dense scan of
// the peak velocity with its own profile construction (every jerk sign pattern of a velocity
// change tried, the fastest valid kept), roots refined by bisection, cruises at the limits.
#include "kr210/motion/scurve.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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

}  // namespace
}  // namespace kr210::motion
