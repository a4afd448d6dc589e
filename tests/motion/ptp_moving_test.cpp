// Synchronised PTP from random moving starts: no false refusals (judged against the room a
// hardest braking needs in either direction, computed here on its own), every refusal names its
// joint, and every axis arrives with the slowest.
#include "kr210/kinematics/model.hpp"
#include "kr210/motion/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

namespace kr210::motion {
namespace {

#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
constexpr int kPtpMovingCaseDivisor = 1;
#else
constexpr int kPtpMovingCaseDivisor = 20;
#endif

/// Furthest point towards `sigma` (+1 up, -1 down) that any trajectory from (p, v, a) must reach:
/// the hardest braking against that direction (jerk -sigma J until the acceleration is -sigma A,
/// then hold it), written from the kinematics of its two pieces. The motion towards sigma ends
/// where the velocity last turns from towards sigma to away from it; a start accelerating
/// towards sigma (v_stop on its side) gets there even when it starts moving away. No
/// trajectory within the limits stays nearer.
double braking_extent(double p, double v, double a, double A, double J, double sigma) {
  v *= sigma;  // towards sigma is positive from here
  a *= sigma;
  double best = 0.0;
  const double t1 = std::max(0.0, (a + A) / J);
  auto x1 = [&](double t) { return v * t + a * t * t / 2.0 - J * t * t * t / 6.0; };
  // Piece 1: v(t) = v + a t - J t^2 / 2 = 0.
  const double disc = a * a + 2.0 * J * v;
  if (disc >= 0.0) {
    for (const double t : {(a - std::sqrt(disc)) / J, (a + std::sqrt(disc)) / J}) {
      if (t > 0.0 && t <= t1) {
        best = std::max(best, x1(t));
      }
    }
  }
  // Piece 2: a = -A from t1 until v = 0.
  const double v1 = v + a * t1 - J * t1 * t1 / 2.0;
  if (v1 > 0.0) {
    best = std::max(best, x1(t1) + v1 * v1 / (2.0 * A));
  }
  return p + sigma * best;
}

// Set KR210_VERBOSE_PTP=1 to list every false refusal and early arrival as a failure.
#define ADD_FAILURE_IF_VERBOSE()                   \
  if (std::getenv("KR210_VERBOSE_PTP") != nullptr) \
  ADD_FAILURE()

TEST(PtpMoving, NoFalseRefusalsAndEveryAxisArrivesTogether) {
  const kinematics::RobotModel model = kinematics::kr210_defaults();
  const JointLimits& l = model.limits;
  std::mt19937_64 rng(16);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int refused = 0;
  int false_refusals = 0;
  int joint_misnamed = 0;
  int early = 0;
  int planned = 0;
  const int n_cases = 20000 / kPtpMovingCaseDivisor;
  for (int n = 0; n < n_cases; ++n) {
    JointState start;
    JointVector target;
    bool truth_feasible = true;
    int infeasible_joint = -1;
    const int near_limit_joint = n % 2 == 0 ? static_cast<int>(rng() % kNumJoints) : -1;
    for (int i = 0; i < kNumJoints; ++i) {
      const double V = l.velocity_rad_s[i];
      const double A = l.acceleration_rad_s2[i];
      const double J = l.jerk_rad_s3[i];
      double v = 0.0;
      double a = 0.0;
      do {
        v = u(rng) * V;
        a = u(rng) * A;
      } while (std::fabs(v + a * std::fabs(a) / (2.0 * J)) > V);
      // In half the cases one joint starts near a limit, moving towards it: the room to brake
      // decides.
      double q = l.lower_rad[i] + u01(rng) * (l.upper_rad[i] - l.lower_rad[i]);
      if (i == near_limit_joint) {
        const double room = u01(rng) * V * V / A;
        q = v >= 0.0 ? l.upper_rad[i] - room : l.lower_rad[i] + room;
      }
      start.q[i] = q;
      start.qd[i] = v;
      start.qdd[i] = a;
      target[i] = l.lower_rad[i] + u01(rng) * (l.upper_rad[i] - l.lower_rad[i]);
      // Both directions: a start moving up while accelerating down must also have room below.
      const double up = braking_extent(q, v, a, A, J, 1.0);
      const double down = braking_extent(q, v, a, A, J, -1.0);
      // 1e-9 rad of rounding either way is left undecided.
      if (up > l.upper_rad[i] + 1e-9 || down < l.lower_rad[i] - 1e-9) {
        if (truth_feasible) {
          infeasible_joint = i;
        }
        truth_feasible = false;
      }
    }
    Trajectory traj;
    PtpRefusal why;
    const PlanStatus status = plan_ptp(l, start, target, PtpOptions{}, traj, &why);
    if (status != PlanStatus::ok) {
      ++refused;
      EXPECT_EQ(status, PlanStatus::out_of_limits) << why.reason;
      EXPECT_GE(why.joint, 0);
      EXPECT_NE(std::string(why.reason).find("position limit"), std::string::npos) << why.reason;
      if (truth_feasible) {
        ++false_refusals;
        ADD_FAILURE_IF_VERBOSE() << "case " << n << " refused (joint " << why.joint + 1 << ": "
                                 << why.reason << ") although braking fits";
      } else {
        const int j = why.joint;
        // Another joint named: a refusal of a feasible joint (counted like a false refusal).
        joint_misnamed += why.joint != infeasible_joint ? 1 : 0;
        if (why.joint != infeasible_joint)
          ADD_FAILURE_IF_VERBOSE()
              << "case " << n << " q " << start.q[j] << " v " << start.qd[j] << " a "
              << start.qdd[j] << " target " << target[j] << " limits [" << l.lower_rad[j] << ", "
              << l.upper_rad[j] << "] extent ["
              << braking_extent(start.q[j], start.qd[j], start.qdd[j], l.acceleration_rad_s2[j],
                                l.jerk_rad_s3[j], -1.0)
              << ", "
              << braking_extent(start.q[j], start.qd[j], start.qdd[j], l.acceleration_rad_s2[j],
                                l.jerk_rad_s3[j], 1.0)
              << "]";
      }
      continue;
    }
    ++planned;
    for (int i = 0; i < kNumJoints; ++i) {
      const AxisProfile& p = traj.axis(i);
      if (p.duration_s() < traj.duration_s() * (1.0 - 1e-9) - 1e-12) {
        ++early;
        ADD_FAILURE_IF_VERBOSE() << "case " << n << " joint " << i + 1 << " arrives at "
                                 << p.duration_s() << " s of " << traj.duration_s() << " s";
      }
      double lo = 0.0;
      double hi = 0.0;
      p.position_range(lo, hi);
      EXPECT_GE(lo, l.lower_rad[i] - 1e-9) << "case " << n;
      EXPECT_LE(hi, l.upper_rad[i] + 1e-9) << "case " << n;
    }
    JointState end;
    traj.sample(traj.duration_s(), end);
    EXPECT_EQ(end.q, target);
  }
  // Issue 16: no false refusals, every refusal names the joint that cannot stay inside, and no
  // axis arrives early (set KR210_VERBOSE_PTP=1 to list each one as a failure).
  EXPECT_EQ(false_refusals, 0);
  EXPECT_EQ(joint_misnamed, 0);
  EXPECT_EQ(early, 0);
  EXPECT_GT(refused, n_cases / 50);  // the near-limit starts do produce right refusals
  EXPECT_GT(planned, n_cases / 2);
  std::printf("cases %d planned %d refused %d false %d early %d\n", n_cases, planned, refused,
              false_refusals, early);
  RecordProperty("refused", refused);
  RecordProperty("early", early);
}

TEST(PtpOptions, MinimumDurationStretchesEveryAxisToIt) {
  const kinematics::RobotModel model = kinematics::kr210_defaults();
  JointState start;
  JointVector target;
  target << 0.4, -0.2, 0.3, 0.5, 0.6, -0.4;
  Trajectory fastest;
  ASSERT_EQ(plan_ptp(model.limits, start, target, 1.0, fastest), PlanStatus::ok);
  PtpOptions options;
  options.min_duration_s = 2.0 * fastest.duration_s();
  Trajectory slow;
  ASSERT_EQ(plan_ptp(model.limits, start, target, options, slow), PlanStatus::ok);
  EXPECT_NEAR(slow.duration_s(), options.min_duration_s, 1e-9);
  for (int i = 0; i < kNumJoints; ++i) {
    EXPECT_NEAR(slow.axis(i).duration_s(), options.min_duration_s, 1e-9) << "joint " << i + 1;
  }
  // Shorter than the fastest: no effect.
  options.min_duration_s = 0.5 * fastest.duration_s();
  ASSERT_EQ(plan_ptp(model.limits, start, target, options, slow), PlanStatus::ok);
  EXPECT_EQ(slow.duration_s(), fastest.duration_s());
  options.min_duration_s = -1.0;
  PtpRefusal why;
  EXPECT_EQ(plan_ptp(model.limits, start, target, options, slow, &why), PlanStatus::invalid_input);
  EXPECT_NE(std::string(why.reason).find("minimum duration"), std::string::npos);
}

TEST(PtpOptions, RefusalNamesTheJointAndWhy) {
  const kinematics::RobotModel model = kinematics::kr210_defaults();
  JointState start;
  JointVector target = JointVector::Zero();
  target[2] = model.limits.upper_rad[2] + 0.1;
  Trajectory t;
  PtpRefusal why;
  EXPECT_EQ(plan_ptp(model.limits, start, target, PtpOptions{}, t, &why),
            PlanStatus::invalid_input);
  EXPECT_EQ(why.joint, 2);
  EXPECT_NE(std::string(why.reason).find("target is outside"), std::string::npos) << why.reason;
  // Rushing at joint 1's upper limit with no room to brake.
  target.setZero();
  start.q[0] = model.limits.upper_rad[0] - 0.01;
  start.qd[0] = model.limits.velocity_rad_s[0];
  EXPECT_EQ(plan_ptp(model.limits, start, target, PtpOptions{}, t, &why),
            PlanStatus::out_of_limits);
  EXPECT_EQ(why.joint, 0);
  EXPECT_NE(std::string(why.reason).find("position limit"), std::string::npos) << why.reason;
}

TEST(PtpSample, GivesTheJerkOfThePiece) {
  const kinematics::RobotModel model = kinematics::kr210_defaults();
  JointState start;
  start.qd[1] = 0.3;
  start.qdd[1] = -1.0;
  JointVector target;
  target << 0.4, -0.2, 0.3, 0.5, 0.6, -0.4;
  Trajectory t;
  ASSERT_EQ(plan_ptp(model.limits, start, target, 1.0, t), PlanStatus::ok);
  int nonzero = 0;
  for (int i = 0; i < kNumJoints; ++i) {
    const AxisProfile& p = t.axis(i);
    for (int k = 0; k < p.segment_count(); ++k) {
      const Segment& seg = p.segment(k);
      JointState s;
      t.sample(seg.t0_s + 0.5 * seg.duration_s, s);
      EXPECT_EQ(s.qddd[i], seg.jerk) << "joint " << i + 1 << " piece " << k;
      nonzero += seg.jerk != 0.0 ? 1 : 0;
      // And it is the slope of the acceleration there.
      JointState a;
      JointState b;
      const double h = 1e-3 * seg.duration_s;
      t.sample(seg.t0_s + 0.5 * seg.duration_s - h, a);
      t.sample(seg.t0_s + 0.5 * seg.duration_s + h, b);
      EXPECT_NEAR((b.qdd[i] - a.qdd[i]) / (2.0 * h), seg.jerk, 1e-6 * (1.0 + std::fabs(seg.jerk)));
    }
  }
  EXPECT_GT(nonzero, 12);
  JointState end;
  t.sample(t.duration_s() + 1.0, end);
  EXPECT_EQ(end.qddd, JointVector::Zero());
}

TEST(AxisProfileCapacity, APieceBeyondTheCapacityIsRefusedNotDropped) {
  AxisProfile p;
  p.set_rest(0.0);
  for (int k = 0; k < AxisProfile::kMaxSegments; ++k) {
    EXPECT_TRUE(p.push(0.1, k % 2 == 0 ? 1.0 : -1.0));
  }
  const double before = p.duration_s();
  EXPECT_FALSE(p.push(0.1, 1.0));
  EXPECT_EQ(p.segment_count(), AxisProfile::kMaxSegments);
  EXPECT_EQ(p.duration_s(), before);
  EXPECT_TRUE(p.push(0.0, 1.0));  // nothing to add
}

}  // namespace
}  // namespace kr210::motion
