// Jerk-limited stop from any state mid-motion.
#include "alloc_guard.hpp"
#include "kr210/kinematics/model.hpp"
#include "kr210/motion/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace kr210::motion {
namespace {

// The property tests run their full counts in optimised builds (the default build of tools/test);
// Debug + sanitizer builds, some hundred times slower here, run a fraction within the CTest
// timeout.
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
constexpr int kStopCaseDivisor = 1;
#else
constexpr int kStopCaseDivisor = 50;
#endif

constexpr int kRandomCases = 10000 / kStopCaseDivisor;

JointLimits limits() {
  return kinematics::kr210_defaults().limits;
}

// Minimum time to brake from velocity v (acceleration 0) to rest, independently of the planner.
double analytic_brake_time(double v, double a, double j) {
  v = std::fabs(v);
  return v >= a * a / j ? v / a + a / j : 2.0 * std::sqrt(v / j);
}

TEST(Stop, FromRandomMidMotionStatesReachesRestWithinLimits) {
  const JointLimits l = limits();
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int inside = 0;
  for (int n = 0; n < kRandomCases; ++n) {
    JointState start;
    JointVector target;
    for (int i = 0; i < kNumJoints; ++i) {
      const double span = l.upper_rad[i] - l.lower_rad[i];
      start.q[i] = l.lower_rad[i] + span * (0.1 + 0.8 * u01(rng));
      target[i] = l.lower_rad[i] + span * (0.1 + 0.8 * u01(rng));
    }
    Trajectory motion;
    ASSERT_EQ(plan_ptp(l, start, target, 0.2 + 0.8 * u01(rng), motion), PlanStatus::ok);
    JointState mid;
    motion.sample(u01(rng) * motion.duration_s(), mid);
    Trajectory stop;
    const PlanStatus status = plan_stop(l, mid, stop);
    ASSERT_TRUE(status == PlanStatus::ok || status == PlanStatus::out_of_limits);
    inside += status == PlanStatus::ok ? 1 : 0;
    // Limits at 1 kHz and at every switching time; jerk per piece.
    const double T = stop.duration_s();
    JointState s;
    auto check = [&](double t) {
      stop.sample(t, s);
      for (int i = 0; i < kNumJoints; ++i) {
        ASSERT_LE(std::fabs(s.qd[i]), l.velocity_rad_s[i] * (1 + 1e-6));
        ASSERT_LE(std::fabs(s.qdd[i]), l.acceleration_rad_s2[i] * (1 + 1e-6));
        if (status == PlanStatus::ok) {
          ASSERT_GE(s.q[i], l.lower_rad[i] - 1e-9);
          ASSERT_LE(s.q[i], l.upper_rad[i] + 1e-9);
        }
      }
    };
    for (double t = 0.0; t < T; t += 1e-3) {
      ASSERT_NO_FATAL_FAILURE(check(t));
    }
    for (int i = 0; i < kNumJoints; ++i) {
      const AxisProfile& p = stop.axis(i);
      ASSERT_LE(p.segment_count(), 3);
      for (int k = 0; k < p.segment_count(); ++k) {
        ASSERT_LE(std::fabs(p.segment(k).jerk), l.jerk_rad_s3[i] * (1 + 1e-6));
        ASSERT_NO_FATAL_FAILURE(check(p.segment(k).t0_s + 1e-9));
        ASSERT_NO_FATAL_FAILURE(check(p.segment(k).t0_s + p.segment(k).duration_s - 1e-9));
      }
      // The stop starts from the given state, continuously.
      ASSERT_NEAR(stop.start_state().q[i], mid.q[i], 0.0);
      JointState first;
      stop.sample(0.0, first);
      ASSERT_EQ(first.qd[i], mid.qd[i]);
      ASSERT_EQ(first.qdd[i], mid.qdd[i]);
    }
    // At rest at the end, reached continuously.
    stop.sample(T, s);
    ASSERT_EQ(s.qd, JointVector::Zero());
    ASSERT_EQ(s.qdd, JointVector::Zero());
    JointState before;
    stop.sample(T - 1e-9, before);
    ASSERT_LE(before.qd.cwiseAbs().maxCoeff(), 1e-6);
    ASSERT_LE((before.q - s.q).cwiseAbs().maxCoeff(), 1e-9);
  }
  EXPECT_GT(inside, kRandomCases * 99 / 100);
}

TEST(Stop, BrakesInTheMinimumTimeFromConstantVelocity) {
  const JointLimits l = limits();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 2000 / kStopCaseDivisor; ++n) {
    JointState start;
    for (int i = 0; i < kNumJoints; ++i) {
      start.qd[i] = l.velocity_rad_s[i] * u(rng) * (n % 3 == 0 ? 0.05 : 1.0);
    }
    Trajectory stop;
    ASSERT_EQ(plan_stop(l, start, stop), PlanStatus::ok);
    double expected = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      const double t_i =
          analytic_brake_time(start.qd[i], l.acceleration_rad_s2[i], l.jerk_rad_s3[i]);
      ASSERT_NEAR(stop.axis(i).duration_s(), t_i, 1e-9);
      expected = std::max(expected, t_i);
    }
    ASSERT_NEAR(stop.duration_s(), expected, 1e-9);
  }
}

TEST(Stop, FromStatesAtTheLimitsKeepsThem) {
  const JointLimits l = limits();
  // Every combination of velocity and acceleration at -limit, 0, +limit on all axes at once.
  for (int vs = -1; vs <= 1; ++vs) {
    for (int as = -1; as <= 1; ++as) {
      JointState start;
      start.q = 0.5 * (l.lower_rad + l.upper_rad);
      start.qd = vs * l.velocity_rad_s;
      start.qdd = as * l.acceleration_rad_s2;
      Trajectory stop;
      const PlanStatus status = plan_stop(l, start, stop);
      ASSERT_TRUE(status == PlanStatus::ok || status == PlanStatus::out_of_limits);
      JointState s;
      for (double t = 0.0; t <= stop.duration_s(); t += 1e-4) {
        stop.sample(t, s);
        // A state at full speed still accelerating must overshoot the velocity limit a little
        // (the acceleration takes a / j to reach zero); nothing else may exceed a limit.
        const double v_over = vs * as > 0
                                  ? 1.0 + 0.5 * (l.acceleration_rad_s2.array().square() /
                                                 (l.jerk_rad_s3.array() * l.velocity_rad_s.array()))
                                                    .maxCoeff()
                                  : 1.0;
        for (int i = 0; i < kNumJoints; ++i) {
          ASSERT_LE(std::fabs(s.qd[i]), l.velocity_rad_s[i] * v_over * (1 + 1e-9));
          ASSERT_LE(std::fabs(s.qdd[i]), l.acceleration_rad_s2[i] * (1 + 1e-9));
        }
      }
      stop.sample(stop.duration_s(), s);
      EXPECT_EQ(s.qd, JointVector::Zero());
    }
  }
}

TEST(Stop, FromBeyondTheAccelerationLimitRampsDownFirst) {
  const JointLimits l = limits();
  JointState start;
  start.qdd[0] = 1.5 * l.acceleration_rad_s2[0];
  start.qd[0] = 0.2;
  Trajectory stop;
  ASSERT_EQ(plan_stop(l, start, stop), PlanStatus::ok);
  JointState s;
  stop.sample(stop.duration_s(), s);
  EXPECT_EQ(s.qd[0], 0.0);
  // Never above the starting acceleration and below the limit after the first ramp.
  for (double t = 0.0; t < stop.duration_s(); t += 1e-4) {
    stop.sample(t, s);
    EXPECT_LE(std::fabs(s.qdd[0]), start.qdd[0] + 1e-12);
  }
}

TEST(Stop, NearALimitAtSpeedReportsOutOfLimitsButStillBrakes) {
  const JointLimits l = limits();
  JointState start;
  start.q[1] = l.upper_rad[1] - 0.01;
  start.qd[1] = l.velocity_rad_s[1];
  Trajectory stop;
  EXPECT_EQ(plan_stop(l, start, stop), PlanStatus::out_of_limits);
  EXPECT_GT(stop.duration_s(), 0.0);
  EXPECT_EQ(stop.end_state().qd, JointVector::Zero());
}

TEST(Stop, RejectsNanAndLeavesOutputUnchanged) {
  const JointLimits l = limits();
  JointState start;
  start.qd[2] = NAN;
  Trajectory stop;
  JointVector q = JointVector::Constant(0.5);
  stop.set_rest(q);
  EXPECT_EQ(plan_stop(l, start, stop), PlanStatus::invalid_input);
  EXPECT_EQ(stop.end_state().q, q);
}

TEST(Stop, PlanningIntoAPreallocatedTrajectoryAllocatesNothing) {
  const JointLimits l = limits();
  JointState start;
  start.qd << 1.0, -0.5, 0.3, 2.0, -1.0, 0.1;
  start.qdd << 2.0, -3.0, 1.0, 0.0, 5.0, -2.0;
  Trajectory stop;
  JointState s;
  kr210::testing::AllocGuard guard;
  const PlanStatus status = plan_stop(l, start, stop);
  for (int k = 0; k < 3000; ++k) {
    stop.sample(k * 1e-3, s);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(status, PlanStatus::ok);
}

}  // namespace
}  // namespace kr210::motion
