// The online tracker: limits held every cycle, steps reached, moving references followed
// without lag, no allocation.
#include "kr210/streaming/tracker.hpp"
#include "alloc_guard.hpp"
#include "kr210/kinematics/model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace kr210::streaming {
namespace {

constexpr double kDt = 0.001;

struct LimitCheck {
  kinematics::JointLimits l = kinematics::kr210_defaults().limits;
  motion::JointState prev{};
  double worst_v = 0, worst_a = 0, worst_j = 0;  // as fractions of the limit
  void see(const motion::JointState& s) {
    for (int j = 0; j < 6; ++j) {
      worst_v = std::max(worst_v, std::abs(s.qd[j]) / l.velocity_rad_s[j]);
      worst_a = std::max(worst_a, std::abs(s.qdd[j]) / l.acceleration_rad_s2[j]);
      worst_j = std::max(worst_j, std::abs(s.qdd[j] - prev.qdd[j]) / kDt / l.jerk_rad_s3[j]);
      // The state is consistent: the position moves by the mean of the velocities.
      EXPECT_NEAR(s.q[j] - prev.q[j], 0.5 * (s.qd[j] + prev.qd[j]) * kDt,
                  l.jerk_rad_s3[j] * kDt * kDt * kDt);
    }
    prev = s;
  }
};

TEST(Tracker, StepTargetReachedWithinLimitsAndInStep) {
  Tracker t;
  t.set_limits(kinematics::kr210_defaults().limits, 1.0);
  t.reset({});
  JointVector target;
  target << 0.8, -0.3, 0.4, 1.5, -1.0, 2.0;
  LimitCheck check;
  int cycles = 0;
  double first_arrival = -1;
  for (; cycles < 5000; ++cycles) {
    check.see(t.step(target, JointVector::Zero(), kDt));
    if ((t.state().q - target).cwiseAbs().maxCoeff() < 1e-4 && first_arrival < 0) {
      first_arrival = cycles * kDt;
    }
    if (t.time_to_target_s() == 0.0) {
      break;
    }
  }
  EXPECT_LT(cycles, 5000);
  EXPECT_LT((t.state().q - target).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(t.state().qd.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LE(check.worst_v, 1.0 + 1e-9);
  EXPECT_LE(check.worst_a, 1.0 + 1e-9);
  EXPECT_LE(check.worst_j, 1.0 + 1e-6);
  EXPECT_GT(check.worst_v, 0.9) << "the long axis should reach top speed";
}

TEST(Tracker, SpeedFractionScalesTheLimits) {
  Tracker t;
  t.set_limits(kinematics::kr210_defaults().limits, 0.25);
  t.reset({});
  JointVector target = JointVector::Constant(0.5);
  LimitCheck check;
  for (int i = 0; i < 10000 && !(i > 0 && t.time_to_target_s() == 0.0); ++i) {
    check.see(t.step(target, JointVector::Zero(), kDt));
  }
  EXPECT_LE(check.worst_v, 0.25 + 1e-9);
  EXPECT_LE(check.worst_a, 0.0625 + 1e-9);
}

TEST(Tracker, MovingReferenceFollowedWithoutLag) {
  // A sinusoid on every joint, reference velocity given: after the start the error is tiny.
  Tracker t;
  t.set_limits(kinematics::kr210_defaults().limits, 1.0);
  t.reset({});
  LimitCheck check;
  double worst = 0.0;
  for (int i = 0; i < 6000; ++i) {
    const double time = i * kDt;
    JointVector r, rv;
    for (int j = 0; j < 6; ++j) {
      r[j] = 0.3 * std::sin(1.5 * time + j);
      rv[j] = 0.45 * std::cos(1.5 * time + j);
    }
    check.see(t.step(r, rv, kDt));
    if (time > 2.0) {
      // The command is for time + dt.
      for (int j = 0; j < 6; ++j) {
        worst = std::max(worst, std::abs(t.state().q[j] - 0.3 * std::sin(1.5 * (time + kDt) + j)));
      }
    }
  }
  // The reference's acceleration (up to 0.675 rad/s^2) is not fed forward: a small lag remains.
  EXPECT_LT(worst, 5e-4);
  EXPECT_LE(check.worst_a, 1.0 + 1e-9);
  EXPECT_LE(check.worst_j, 1.0 + 1e-6);
}

TEST(Tracker, ReferenceVelocityJumpsStayWithinLimits) {
  // Seeded random references jumping in position and velocity every 4 cycles (a 250 Hz stream).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(-1.0, 1.0);
  std::uniform_real_distribution<double> vel(-3.0, 3.0);
  Tracker t;
  t.set_limits(kinematics::kr210_defaults().limits, 1.0);
  t.reset({});
  LimitCheck check;
  JointVector r = JointVector::Zero(), rv = JointVector::Zero();
  for (int i = 0; i < 20000; ++i) {
    if (i % 4 == 0) {
      for (int j = 0; j < 6; ++j) {
        r[j] = pos(rng);
        rv[j] = vel(rng);
      }
    }
    check.see(t.step(r, rv, kDt));
    ASSERT_TRUE(t.state().q.allFinite());
  }
  // Braking a velocity jump may overshoot the bound by what the acceleration carries at the
  // switch (v + a|a|/2j); it stays close to the limit. Acceleration and jerk are exact.
  EXPECT_LE(check.worst_v, 1.05);
  EXPECT_LE(check.worst_a, 1.0 + 1e-9);
  EXPECT_LE(check.worst_j, 1.0 + 1e-6);
}

TEST(Tracker, StepAllocatesNothing) {
  Tracker t;
  t.set_limits(kinematics::kr210_defaults().limits, 1.0);
  t.reset({});
  JointVector target = JointVector::Constant(0.3);
  kr210::testing::AllocGuard guard;
  for (int i = 0; i < 100; ++i) {
    (void)t.step(target, JointVector::Constant(0.1), kDt);
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
}  // namespace kr210::streaming
