// Synchronised jerk-limited PTP: limits at every sample, continuity, exact end, minimum time.
#include "alloc_guard.hpp"
#include "kr210/kinematics/model.hpp"
#include "kr210/motion/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace kr210::motion {
namespace {

// The property tests run their full counts in optimised builds (the default build of tools/test);
// Debug + sanitizer builds, some hundred times slower here, run a fraction within the CTest
// timeout.
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
constexpr int kPtpCaseDivisor = 1;
#else
constexpr int kPtpCaseDivisor = 50;
#endif

constexpr int kRandomCases = 10000 / kPtpCaseDivisor;

JointLimits limits() {
  return kinematics::kr210_defaults().limits;
}

JointLimits scaled(const JointLimits& l, double s) {
  JointLimits out = l;
  out.velocity_rad_s *= s;
  out.acceleration_rad_s2 *= s * s;
  out.jerk_rad_s3 *= s * s * s;
  return out;
}

/// Checks every property of a planned profile trajectory against `lim` (scaled limits) and the
/// position limits of `pos`. Returns false at the first failure (with a gtest message).
void check_trajectory(const Trajectory& traj, const JointLimits& lim, const JointLimits& pos,
                      const JointVector& target) {
  constexpr double kRel = 1e-6;
  ASSERT_EQ(traj.kind(), Trajectory::Kind::profile);
  const double T = traj.duration_s();
  JointState s;
  // Plain comparisons first (the 1 kHz loop runs 30 million times over the suite), gtest
  // assertions only to report a failure.
  auto check_state = [&](const JointState& st, double t) {
    const bool ok = (st.qd.array().abs() <= lim.velocity_rad_s.array() * (1 + kRel)).all() &&
                    (st.qdd.array().abs() <= lim.acceleration_rad_s2.array() * (1 + kRel)).all() &&
                    (st.q.array() >= pos.lower_rad.array() - 1e-9).all() &&
                    (st.q.array() <= pos.upper_rad.array() + 1e-9).all();
    if (ok) {
      return;
    }
    for (int i = 0; i < kNumJoints; ++i) {
      ASSERT_LE(std::fabs(st.qd[i]), lim.velocity_rad_s[i] * (1 + kRel))
          << "joint " << i << " t " << t;
      ASSERT_LE(std::fabs(st.qdd[i]), lim.acceleration_rad_s2[i] * (1 + kRel))
          << "joint " << i << " t " << t;
      ASSERT_GE(st.q[i], pos.lower_rad[i] - 1e-9) << "joint " << i << " t " << t;
      ASSERT_LE(st.q[i], pos.upper_rad[i] + 1e-9) << "joint " << i << " t " << t;
    }
  };
  const int n = static_cast<int>(std::ceil(T / 1e-3));
  for (int k = 0; k <= n; ++k) {
    const double t = std::min(T, k * 1e-3);
    traj.sample(t, s);
    check_state(s, t);
  }
  // Switching times: the jerk of each piece is within the limit, and position, velocity and
  // acceleration are continuous there (sampled from both sides).
  constexpr double eps = 1e-9;
  JointState a;
  JointState b;
  for (int i = 0; i < kNumJoints; ++i) {
    const AxisProfile& p = traj.axis(i);
    for (int k = 0; k < p.segment_count(); ++k) {
      const Segment& seg = p.segment(k);
      ASSERT_LE(std::fabs(seg.jerk), lim.jerk_rad_s3[i] * (1 + kRel)) << "joint " << i;
      for (double t : {seg.t0_s, seg.t0_s + seg.duration_s}) {
        traj.sample(t - eps, a);
        traj.sample(t + eps, b);
        check_state(a, t - eps);
        check_state(b, t + eps);
        const double jm = lim.jerk_rad_s3[i];
        ASSERT_NEAR(a.qdd[i], b.qdd[i], 2 * eps * jm * (1 + kRel) + 1e-12)
            << "joint " << i << " t " << t;
        ASSERT_NEAR(a.qd[i], b.qd[i], 2 * eps * lim.acceleration_rad_s2[i] + 1e-12);
        ASSERT_NEAR(a.q[i], b.q[i], 2 * eps * lim.velocity_rad_s[i] + 1e-12);
      }
    }
  }
  // Exact end, reached continuously.
  traj.sample(T, s);
  for (int i = 0; i < kNumJoints; ++i) {
    ASSERT_NEAR(s.q[i], target[i], 1e-9);
    ASSERT_EQ(s.qd[i], 0.0);
    ASSERT_EQ(s.qdd[i], 0.0);
  }
  ASSERT_NEAR((traj.end_state().q - target).norm(), 0.0, 1e-9);
  traj.sample(T + 1.0, b);
  ASSERT_EQ(b.q, s.q);
  traj.sample(T - eps, a);
  ASSERT_LE((a.q - target).cwiseAbs().maxCoeff(), 1e-8);
  ASSERT_LE(a.qd.cwiseAbs().maxCoeff(), 1e-6);
  ASSERT_LE(a.qdd.cwiseAbs().maxCoeff(), 1e-6);
}

JointVector random_in(std::mt19937_64& rng, const JointLimits& l, double margin) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) {
    const double span = l.upper_rad[i] - l.lower_rad[i];
    q[i] = std::uniform_real_distribution<double>(l.lower_rad[i] + margin * span,
                                                  l.upper_rad[i] - margin * span)(rng);
  }
  return q;
}

TEST(Ptp, RandomStatesAndTargetsKeepEveryLimit) {
  const JointLimits l = limits();
  std::mt19937_64 rng(20261212);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int ok = 0;
  int rejected = 0;
  for (int n = 0; n < kRandomCases; ++n) {
    const double speed = std::uniform_real_distribution<double>(0.05, 1.0)(rng);
    const JointLimits ls = scaled(l, speed);
    JointState start;
    start.q = random_in(rng, l, 0.02);
    // Half the cases start at rest, the others moving (within the scaled limits).
    if (n % 2 == 1) {
      for (int i = 0; i < kNumJoints; ++i) {
        start.qd[i] = 0.9 * ls.velocity_rad_s[i] * u(rng);
        start.qdd[i] = 0.9 * ls.acceleration_rad_s2[i] * u(rng);
        const double v_stop =
            start.qd[i] + start.qdd[i] * std::fabs(start.qdd[i]) / (2.0 * ls.jerk_rad_s3[i]);
        if (std::fabs(v_stop) > ls.velocity_rad_s[i]) {
          start.qdd[i] = 0.0;
        }
      }
    }
    // Some tiny moves so that phases collapse.
    JointVector target = random_in(rng, l, 0.0);
    if (n % 7 == 0) {
      for (int i = 0; i < kNumJoints; ++i) {
        target[i] = std::clamp(start.q[i] + 1e-4 * u(rng), l.lower_rad[i], l.upper_rad[i]);
      }
    }
    Trajectory traj;
    const PlanStatus status = plan_ptp(l, start, target, speed, traj);
    if (status == PlanStatus::out_of_limits) {
      ++rejected;  // the move would overshoot a position limit (start moving towards it)
      continue;
    }
    ASSERT_EQ(status, PlanStatus::ok) << "case " << n;
    ++ok;
    ASSERT_NO_FATAL_FAILURE(check_trajectory(traj, ls, l, target)) << "case " << n;
  }
  EXPECT_GT(ok, kRandomCases * 85 / 100);
  EXPECT_EQ(ok + rejected, kRandomCases);
}

TEST(Ptp, SynchronisedMoveTakesTheSlowestAxisTime) {
  const JointLimits l = limits();
  std::mt19937_64 rng(7);
  for (int n = 0; n < 2000 / kPtpCaseDivisor; ++n) {
    JointState start;
    start.q = random_in(rng, l, 0.0);
    const JointVector target = random_in(rng, l, 0.0);
    const double speed = std::uniform_real_distribution<double>(0.1, 1.0)(rng);
    Trajectory traj;
    ASSERT_EQ(plan_ptp(l, start, target, speed, traj), PlanStatus::ok);
    double slowest = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      AxisProfile single;
      const AxisLimits al{l.velocity_rad_s[i] * speed, l.acceleration_rad_s2[i] * speed * speed,
                          l.jerk_rad_s3[i] * speed * speed * speed};
      ASSERT_EQ(plan_axis_fastest(al, {start.q[i], 0, 0}, target[i], single), ScurveStatus::ok);
      slowest = std::max(slowest, single.duration_s());
    }
    ASSERT_NEAR(traj.duration_s(), slowest, 1e-12 * slowest);
    // Every axis that moves arrives at the common time (none rests early).
    for (int i = 0; i < kNumJoints; ++i) {
      if (start.q[i] != target[i]) {
        ASSERT_NEAR(traj.axis(i).duration_s(), slowest, 1e-9) << "joint " << i;
      }
    }
  }
}

TEST(Ptp, TruncateEndsTheMoveMovingAtThatInstant) {
  const JointLimits l = limits();
  JointState start;
  JointVector target = JointVector::Constant(0.5);
  Trajectory traj;
  ASSERT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::ok);
  const double full = traj.duration_s();
  const double cut = 0.6 * full;
  JointState at_cut;
  traj.sample(cut, at_cut);
  Trajectory original = traj;
  {
    kr210::testing::AllocGuard guard;
    traj.truncate(cut);
  }
  EXPECT_DOUBLE_EQ(traj.duration_s(), cut);
  EXPECT_EQ(traj.end_state().q, at_cut.q);
  EXPECT_EQ(traj.end_state().qd, at_cut.qd);
  EXPECT_GT(traj.end_state().qd.cwiseAbs().maxCoeff(), 0.0);
  JointState after;
  traj.sample(cut + 1.0, after);
  EXPECT_EQ(after.q, at_cut.q);
  // Earlier samples are the original's.
  JointState a;
  JointState b;
  traj.sample(0.5 * cut, a);
  original.sample(0.5 * cut, b);
  EXPECT_EQ(a.q, b.q);
  // Outside (0, duration) nothing changes.
  traj.truncate(0.0);
  traj.truncate(2.0 * full);
  traj.truncate(std::nan(""));
  EXPECT_DOUBLE_EQ(traj.duration_s(), cut);
}

TEST(Ptp, SpeedScalesTimeByItsInverse) {
  const JointLimits l = limits();
  JointState start;
  JointVector target;
  target << 1.0, -0.5, 0.7, 2.0, -1.0, 3.0;
  Trajectory full;
  Trajectory half;
  ASSERT_EQ(plan_ptp(l, start, target, 1.0, full), PlanStatus::ok);
  ASSERT_EQ(plan_ptp(l, start, target, 0.5, half), PlanStatus::ok);
  EXPECT_NEAR(half.duration_s(), 2.0 * full.duration_s(), 1e-9);
  JointState a;
  JointState b;
  for (double f : {0.1, 0.3, 0.5, 0.77}) {
    full.sample(f * full.duration_s(), a);
    half.sample(f * half.duration_s(), b);
    EXPECT_LE((a.q - b.q).cwiseAbs().maxCoeff(), 1e-9);  // same path
  }
}

TEST(Ptp, StartMovingAwayOvershootsAndReturns) {
  const JointLimits l = limits();
  JointState start;
  start.qd[0] = -0.9 * l.velocity_rad_s[0];  // moving away from a target at +0.1
  JointVector target = JointVector::Zero();
  target[0] = 0.1;
  Trajectory traj;
  ASSERT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::ok);
  ASSERT_NO_FATAL_FAILURE(check_trajectory(traj, l, l, target));
  double lo = 0.0;
  double hi = 0.0;
  traj.axis(0).position_range(lo, hi);
  EXPECT_LT(lo, -0.1);  // it must brake first
}

TEST(Ptp, FastStartTowardsNearTargetOvershootsThenReturns) {
  const JointLimits l = limits();
  JointState start;
  start.qd[1] = 0.95 * l.velocity_rad_s[1];
  JointVector target = JointVector::Zero();
  target[1] = 0.01;  // far less than the braking distance
  Trajectory traj;
  ASSERT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::ok);
  ASSERT_NO_FATAL_FAILURE(check_trajectory(traj, l, l, target));
  double lo = 0.0;
  double hi = 0.0;
  traj.axis(1).position_range(lo, hi);
  EXPECT_GT(hi, 0.1);
}

TEST(Ptp, LoweringTheOverrideMidMotionSlowsDownWithinTheRealLimits) {
  const JointLimits l = limits();
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 500 / kPtpCaseDivisor + 1; ++n) {
    JointState start;
    JointVector target;
    for (int i = 0; i < kNumJoints; ++i) {
      start.q[i] = 0.5 * u(rng);
      target[i] = 0.5 * u(rng);
      start.qd[i] = 0.5 * l.velocity_rad_s[i] * u(rng);  // beyond the 10 % limits
    }
    Trajectory traj;
    const PlanStatus status = plan_ptp(l, start, target, 0.1, traj);
    if (status == PlanStatus::out_of_limits) {
      continue;
    }
    ASSERT_EQ(status, PlanStatus::ok);
    JointState s;
    for (double t = 0.0; t <= traj.duration_s(); t += 1e-3) {
      traj.sample(t, s);
      for (int i = 0; i < kNumJoints; ++i) {
        ASSERT_LE(std::fabs(s.qd[i]),
                  std::max(std::fabs(start.qd[i]), 0.1 * l.velocity_rad_s[i]) + 1e-9);
        ASSERT_LE(std::fabs(s.qdd[i]), l.acceleration_rad_s2[i] * 0.01 * (1 + 1e-9));
      }
    }
    traj.sample(traj.duration_s(), s);
    ASSERT_LE((s.q - target).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Ptp, RejectsInvalidInput) {
  const JointLimits l = limits();
  JointState start;
  Trajectory traj;
  JointVector target = JointVector::Zero();
  EXPECT_EQ(plan_ptp(l, start, target, 0.0, traj), PlanStatus::invalid_input);
  EXPECT_EQ(plan_ptp(l, start, target, 1.01, traj), PlanStatus::invalid_input);
  EXPECT_EQ(plan_ptp(l, start, target, NAN, traj), PlanStatus::invalid_input);
  target[2] = l.upper_rad[2] + 0.01;
  EXPECT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::invalid_input);
  target[2] = 0.0;
  target[4] = NAN;
  EXPECT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::invalid_input);
  target[4] = 0.0;
  start.q[0] = l.lower_rad[0] - 0.1;
  EXPECT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::invalid_input);
  start.q[0] = 0.0;
  start.qd[3] = 1.5 * l.velocity_rad_s[3];
  EXPECT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::invalid_input);
  start.qd[3] = 0.0;
  start.qdd[3] = 1.5 * l.acceleration_rad_s2[3];
  EXPECT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::invalid_input);
  // At the velocity limit and still accelerating: the velocity limit cannot be kept.
  start.qdd[3] = 0.5 * l.acceleration_rad_s2[3];
  start.qd[3] = l.velocity_rad_s[3];
  EXPECT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::invalid_input);
}

TEST(Ptp, RejectsStartWhoseBrakingLeavesTheLimits) {
  const JointLimits l = limits();
  JointState start;
  start.q[1] = l.upper_rad[1] - 0.01;
  start.qd[1] = l.velocity_rad_s[1];  // full speed 10 mrad before the limit
  Trajectory traj;
  EXPECT_EQ(plan_ptp(l, start, JointVector::Zero(), 1.0, traj), PlanStatus::out_of_limits);
}

TEST(Ptp, PlanningSamplingAndCopyAllocateNothing) {
  const JointLimits l = limits();
  JointState start;
  start.qd[0] = 0.3;
  start.qdd[2] = -1.0;
  JointVector target;
  target << 1.0, -0.5, 0.7, 2.0, -1.0, 3.0;
  Trajectory traj;
  Trajectory copy;
  JointState s;
  kr210::testing::AllocGuard guard;
  const PlanStatus status = plan_ptp(l, start, target, 0.7, traj);
  for (int k = 0; k < 5000; ++k) {
    traj.sample(k * 1e-3, s);
  }
  copy = traj;
  Trajectory constructed(traj);
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(status, PlanStatus::ok);
  EXPECT_EQ(constructed.duration_s(), traj.duration_s());
  EXPECT_EQ(copy.end_state().q, target);
}

// The profile without a zero-acceleration point (issue 30: joint 2 braking at a0 = -5.27 rad/s^2
// towards a target just beyond its stop) is planned without allocating, and it is what joint 2
// takes: the acceleration keeps its sign from start to end.
TEST(Ptp, ABrakingStartKeepsItsAccelerationSignWithoutAllocating) {
  const JointLimits l = limits();
  JointState start;
  start.q[1] = 0.2;
  start.qd[1] = 1.0717;
  start.qdd[1] = -5.2718;
  JointVector target = start.q;
  target[1] += 0.1287;
  target[0] = 0.005;  // a short move of joint 1 (0.18 s), stretched to joint 2's time
  Trajectory traj;
  kr210::testing::AllocGuard guard;
  const PlanStatus status = plan_ptp(l, start, target, 1.0, traj);
  EXPECT_EQ(guard.allocations(), 0u);
  ASSERT_EQ(status, PlanStatus::ok);
  EXPECT_NEAR(traj.duration_s(), 0.3064, 5e-4);  // the old peak-velocity family: 0.3925 s
  const AxisProfile& p = traj.axis(1);
  for (int k = 0; k < p.segment_count(); ++k) {
    EXPECT_LT(p.segment(k).start.a, 0.0) << "piece " << k;
  }
  EXPECT_EQ(traj.end_state().q, target);
}

// The same braking joint 2 next to a slower joint 1 (a 0.05 rad move from rest, 0.3764 s): joint 2
// is stretched to exactly that by braking hard and then at a held lower deceleration (the
// peak-velocity family has no profile between 0.3064 s and 0.3926 s here, which made the whole
// move 0.3926 s).
TEST(Ptp, ABrakingStartStretchesToTheSlowerAxis) {
  const JointLimits l = limits();
  JointState start;
  start.q[1] = 0.2;
  start.qd[1] = 1.0717;
  start.qdd[1] = -5.2718;
  JointVector target = start.q;
  target[1] += 0.1287;
  target[0] = 0.05;
  AxisProfile joint1;
  ASSERT_EQ(plan_axis_fastest({l.velocity_rad_s[0], l.acceleration_rad_s2[0], l.jerk_rad_s3[0]},
                              {0.0, 0.0, 0.0}, 0.05, joint1),
            ScurveStatus::ok);
  Trajectory traj;
  ASSERT_EQ(plan_ptp(l, start, target, 1.0, traj), PlanStatus::ok);
  EXPECT_NEAR(traj.duration_s(), joint1.duration_s(), 1e-9);
  EXPECT_NEAR(traj.axis(1).duration_s(), traj.duration_s(), 1e-9);
  for (double t = 0.0; t <= traj.duration_s(); t += 1e-4) {
    JointState x;
    traj.sample(t, x);
    ASSERT_LE(std::fabs(x.qdd[1]), l.acceleration_rad_s2[1] * (1.0 + 1e-9));
    ASSERT_LE(std::fabs(x.qd[1]), l.velocity_rad_s[1] * (1.0 + 1e-9));
  }
  EXPECT_EQ(traj.end_state().q, target);
}

}  // namespace
}  // namespace kr210::motion
