// One-axis profiles: the analytic minimum time of a rest-to-rest move, limits and continuity.
#include "kr210/motion/scurve.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace kr210::motion {
namespace {

// The property tests run their full counts in optimised builds (the default build of tools/test);
// Debug + sanitizer builds, some hundred times slower here, run a fraction within the CTest
// timeout.
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
constexpr int kScurveCaseDivisor = 1;
#else
constexpr int kScurveCaseDivisor = 20;
#endif

// Minimum time of a rest-to-rest jerk-limited move of distance d > 0, written independently of
// the planner from the textbook case split (a_max reached or not, v_max reached or not).
double analytic_min_time(double d, double v, double a, double j) {
  // Time to accelerate from rest to velocity w (and back, by symmetry the same).
  auto accel_time = [&](double w) {
    return w >= a * a / j ? w / a + a / j : 2.0 * std::sqrt(w / j);
  };
  const double t_v = accel_time(v);
  if (d >= v * t_v) {
    return d / v + t_v;  // cruise at v: two ramps of t_v plus (d - v t_v) / v
  }
  // No cruise: d = w * accel_time(w) for the peak velocity w.
  double w = 0.0;
  if (d >= 2.0 * a * a * a / (j * j)) {
    w = 0.5 * a * (-a / j + std::sqrt(a * a / (j * j) + 4.0 * d / a));
  } else {
    w = std::cbrt(d * std::sqrt(j) / 2.0);
    w = w * w;
  }
  return 2.0 * accel_time(w);
}

TEST(Scurve, RestToRestTakesAnalyticMinimumTime) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> log_u(-3.0, 1.0);
  for (int n = 0; n < 20000 / kScurveCaseDivisor; ++n) {
    const AxisLimits l{std::pow(10.0, log_u(rng)) * 2.0, std::pow(10.0, log_u(rng)) * 5.0,
                       std::pow(10.0, log_u(rng)) * 30.0};
    const double d = std::pow(10.0, log_u(rng) * 1.5) * (n % 2 == 0 ? 1.0 : -1.0);
    const double p0 = std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
    AxisProfile p;
    ASSERT_EQ(plan_axis_fastest(l, {p0, 0.0, 0.0}, p0 + d, p), ScurveStatus::ok);
    const double expected = analytic_min_time(std::fabs(d), l.velocity, l.acceleration, l.jerk);
    ASSERT_NEAR(p.duration_s(), expected, 1e-6 + 1e-9 * expected)
        << "d " << d << " v " << l.velocity << " a " << l.acceleration << " j " << l.jerk;
  }
}

TEST(Scurve, TinyMoveCollapsesPhases) {
  const AxisLimits l{2.0, 6.0, 30.0};
  AxisProfile p;
  ASSERT_EQ(plan_axis_fastest(l, {0.0, 0.0, 0.0}, 1e-9, p), ScurveStatus::ok);
  EXPECT_NEAR(p.duration_s(), 4.0 * std::cbrt(1e-9 / 60.0), 1e-9);
  EXPECT_LE(p.segment_count(), 5);  // jerk up, down, down, up (+ a cruise of rounding size)
  const AxisState end = p.sample(p.duration_s());
  EXPECT_EQ(end.p, 1e-9);
  EXPECT_EQ(end.v, 0.0);
}

TEST(Scurve, ZeroMoveFromRestIsEmpty) {
  AxisProfile p;
  ASSERT_EQ(plan_axis_fastest({1.0, 1.0, 1.0}, {0.3, 0.0, 0.0}, 0.3, p), ScurveStatus::ok);
  EXPECT_EQ(p.duration_s(), 0.0);
  EXPECT_EQ(p.sample(1.0).p, 0.3);
}

TEST(Scurve, InvalidLimitsRejected) {
  AxisProfile p;
  EXPECT_EQ(plan_axis_fastest({0.0, 1.0, 1.0}, {}, 1.0, p), ScurveStatus::invalid_input);
  EXPECT_EQ(plan_axis_fastest({1.0, 1.0, 1.0}, {NAN, 0.0, 0.0}, 1.0, p),
            ScurveStatus::invalid_input);
  EXPECT_EQ(plan_axis_stop({1.0, -1.0, 1.0}, {}, p), ScurveStatus::invalid_input);
}

TEST(Scurve, StretchedMoveLastsTheRequestedTime) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const AxisLimits l{2.0, 6.0, 30.0};
  int stretched = 0;
  for (int n = 0; n < 5000 / kScurveCaseDivisor; ++n) {
    const AxisState s{0.0, 0.8 * l.velocity * u(rng) * 0.5, 0.5 * l.acceleration * u(rng)};
    const double target = 2.0 * u(rng);
    AxisProfile fast;
    ASSERT_EQ(plan_axis_fastest(l, s, target, fast), ScurveStatus::ok);
    const double t = fast.duration_s() * (1.0 + 3.0 * (u(rng) + 1.0));
    AxisProfile p;
    if (plan_axis_timed(l, s, target, t, p) != ScurveStatus::ok) {
      continue;  // degenerate: braking exactly onto the target (the PTP then holds the axis)
    }
    ++stretched;
    ASSERT_NEAR(p.duration_s(), t, 1e-9 * t + 1e-12);
    const AxisState before_end = p.sample(t - 1e-9);
    ASSERT_NEAR(before_end.p, target, 1e-8);
    ASSERT_NEAR(before_end.v, 0.0, 1e-6);
    for (int i = 0; i < p.segment_count(); ++i) {
      ASSERT_LE(std::fabs(p.segment(i).jerk), l.jerk * (1.0 + 1e-9));
      ASSERT_LE(std::fabs(p.segment(i).start.v), l.velocity * (1.0 + 1e-9));
      ASSERT_LE(std::fabs(p.segment(i).start.a), l.acceleration * (1.0 + 1e-9));
    }
  }
  EXPECT_GT(stretched, 4900 / kScurveCaseDivisor);
}

}  // namespace
}  // namespace kr210::motion
