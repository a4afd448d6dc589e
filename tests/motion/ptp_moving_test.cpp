// Synchronised PTP from random moving starts: no false refusals (judged against the room a
// hardest braking needs in either direction, computed here on its own, in closed form and by a
// time-discretised reachability check), every refusal names its joint, every accepted plan keeps
// the limits at every sample, and every axis arrives with the slowest.
#include "kr210/kinematics/model.hpp"
#include "kr210/motion/motion.hpp"

#include <gtest/gtest.h>

#include <algorithm>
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

/// The same extent by a direct time-discretised reachability check, sharing nothing with the
/// closed form above nor with the planner: of all trajectories within |a| <= A, |j| <= J the one
/// with the least velocity towards sigma at every instant is jerk -sigma J while a > -sigma A,
/// then a held at -sigma A (a(t), and so v(t), is pointwise smallest); every trajectory's
/// position towards sigma is at least its position up to where its velocity turns away for good
/// (v <= 0 and a <= 0 towards sigma), so no trajectory can stay nearer than its furthest point.
/// Integrated in steps of dt (exactly per step: the jerk is constant within one, split where a
/// reaches the limit), the furthest point taken where v crosses zero inside a step. Nothing
/// here asks for a = 0: a reversing move needs only v to reach 0.
double discretised_extent(double p, double v, double a, double A, double J, double sigma) {
  double x = 0.0;
  double vv = sigma * v;
  double aa = sigma * a;
  double best = 0.0;
  constexpr double kDt = 1e-3;
  auto advance = [&](double t, double j) {
    // Furthest point inside the piece: where v = vv + aa s + j s^2 / 2 falls through zero.
    if (j != 0.0) {
      const double disc = aa * aa - 2.0 * j * vv;
      if (disc >= 0.0) {
        for (const double r : {(-aa + std::sqrt(disc)) / j, (-aa - std::sqrt(disc)) / j}) {
          if (r > 0.0 && r < t) {
            best = std::max(best, x + r * (vv + r * (aa / 2.0 + r * j / 6.0)));
          }
        }
      }
    } else if (aa != 0.0) {
      const double r = -vv / aa;
      if (r > 0.0 && r < t) {
        best = std::max(best, x + r * (vv + r * aa / 2.0));
      }
    }
    x += t * (vv + t * (aa / 2.0 + t * j / 6.0));
    vv += t * (aa + t * j / 2.0);
    aa += t * j;
    best = std::max(best, x);
  };
  for (int k = 0; k < 1000000 && !(vv <= 0.0 && aa <= 0.0); ++k) {
    const double to_limit = (aa + A) / J;  // time until a = -A at jerk -J
    if (to_limit >= kDt) {
      advance(kDt, -J);
    } else {
      advance(std::max(0.0, to_limit), -J);
      aa = -A;
      advance(kDt - std::max(0.0, to_limit), 0.0);
    }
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
  int sampled_violations = 0;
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
      const double up = discretised_extent(q, v, a, A, J, 1.0);
      const double down = discretised_extent(q, v, a, A, J, -1.0);
      // The closed form agrees (a check of both references).
      EXPECT_NEAR(braking_extent(q, v, a, A, J, 1.0), up, 1e-9);
      EXPECT_NEAR(braking_extent(q, v, a, A, J, -1.0), down, 1e-9);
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
    // The accepted plan sampled at the 4 ms cycle and at every piece boundary of every axis:
    // position, velocity and acceleration within their limits.
    bool violates = false;
    auto check = [&](double t) {
      JointState x;
      traj.sample(t, x);
      for (int i = 0; i < kNumJoints; ++i) {
        violates = violates || x.q[i] < l.lower_rad[i] - 1e-9 || x.q[i] > l.upper_rad[i] + 1e-9 ||
                   std::fabs(x.qd[i]) > l.velocity_rad_s[i] * (1.0 + 1e-9) ||
                   std::fabs(x.qdd[i]) > l.acceleration_rad_s2[i] * (1.0 + 1e-9);
      }
    };
    for (double t = 0.0; t < traj.duration_s(); t += 0.004) {
      check(t);
    }
    for (int i = 0; i < kNumJoints; ++i) {
      for (int k = 0; k < traj.axis(i).segment_count(); ++k) {
        check(traj.axis(i).segment(k).t0_s);
      }
    }
    check(traj.duration_s());
    if (violates) {
      ++sampled_violations;
      ADD_FAILURE() << "case " << n << ": a sample leaves a limit";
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
  EXPECT_EQ(sampled_violations, 0);
  std::printf(
      "moving starts %d: planned %d refused %d, false refusals %d (against the time-discretised "
      "reachability of the position extremes), early arrivals %d, accepted plans with a sample "
      "beyond a limit %d\n",
      n_cases, planned, refused, false_refusals, early, sampled_violations);
  RecordProperty("refused", refused);
  RecordProperty("early", early);
}

// Issue 30's example (joint 2 rushing up towards its upper limit while accelerating): even the
// hardest braking passes 1.4835 rad (it reaches 1.48813; a Ruckig trajectory from this start,
// sampled, reaches the same 1.48813, though its get_position_extrema() reports 1.4382), so the
// refusal is right. 6 mrad lower the same start fits only by reversing with a != 0 where v = 0
// (a stop to v = 0 and a = 0 would reach 1.4922): accepted, and inside at every sample.
TEST(PtpMoving, AReversalNeedsOnlyTheVelocityToReachZeroInside) {
  const kinematics::RobotModel model = kinematics::kr210_defaults();
  const JointLimits& l = model.limits;
  const int j = 1;
  const double A = l.acceleration_rad_s2[j];
  const double J = l.jerk_rad_s3[j];
  JointState start;
  start.q[j] = 1.0228;
  start.qd[j] = 1.0722;
  start.qdd[j] = 4.2552;
  JointVector target = JointVector::Zero();
  target[j] = -0.1277;
  EXPECT_NEAR(discretised_extent(start.q[j], start.qd[j], start.qdd[j], A, J, 1.0), 1.48813, 1e-5);
  EXPECT_GT(discretised_extent(start.q[j], start.qd[j], start.qdd[j], A, J, 1.0), l.upper_rad[j]);
  Trajectory traj;
  PtpRefusal why;
  EXPECT_EQ(plan_ptp(l, start, target, PtpOptions{}, traj, &why), PlanStatus::out_of_limits);
  EXPECT_EQ(why.joint, j);
  start.q[j] -= 0.006;
  AxisProfile stop;
  ASSERT_EQ(
      plan_axis_stop({l.velocity_rad_s[j], A, J}, {start.q[j], start.qd[j], start.qdd[j]}, stop),
      ScurveStatus::ok);
  EXPECT_GT(stop.end().p, l.upper_rad[j]);  // a full stop does not fit ...
  ASSERT_EQ(plan_ptp(l, start, target, PtpOptions{}, traj, &why), PlanStatus::ok) << why.reason;
  double peak = -1e9;
  double a_at_peak = 0.0;
  for (double t = 0.0; t <= traj.duration_s(); t += 1e-5) {
    JointState x;
    traj.sample(t, x);
    ASSERT_LE(x.q[j], l.upper_rad[j] + 1e-9) << "t " << t;
    if (x.q[j] > peak) {
      peak = x.q[j];
      a_at_peak = x.qdd[j];
    }
  }
  EXPECT_LT(a_at_peak, -0.5 * A);  // ... the reversal turns with the acceleration at work
  JointState end;
  traj.sample(traj.duration_s(), end);
  EXPECT_EQ(end.q, target);
}

// Moving starts near their targets (each axis up to twice its stop distance away, either side):
// the synchronised move lasts as long as its slowest axis alone wherever the other axes can be
// stretched to that time. Where the peak-velocity family cannot (a braking start near its
// target), a hard-then-held or a held-then-hard braking does (issue 30: 109 of 1,969 such
// moves were longer than Ruckig's before, up to 1.27x; 10 after, up to 1.08x, in a side-by-side
// comparison outside the repository). The count is printed; the bound guards the figure.
TEST(PtpMoving, NearTargetMovesLastAsLongAsTheirSlowestAxis) {
  const kinematics::RobotModel model = kinematics::kr210_defaults();
  const JointLimits& l = model.limits;
  std::mt19937_64 rng(30);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int n_cases = 2000 / kPtpMovingCaseDivisor;
  int planned = 0;
  int longer = 0;
  double worst = 1.0;
  for (int n = 0; n < n_cases; ++n) {
    JointState start;
    JointVector target;
    double slowest = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      const AxisLimits al{l.velocity_rad_s[i], l.acceleration_rad_s2[i], l.jerk_rad_s3[i]};
      double v = 0.0;
      double a = 0.0;
      do {
        v = u(rng) * al.velocity;
        a = u(rng) * al.acceleration;
      } while (std::fabs(v + a * std::fabs(a) / (2.0 * al.jerk)) > al.velocity);
      const double q = l.lower_rad[i] + (0.2 + 0.6 * u01(rng)) * (l.upper_rad[i] - l.lower_rad[i]);
      AxisProfile stop;
      ASSERT_EQ(plan_axis_stop(al, {q, v, a}, stop), ScurveStatus::ok);
      const double t =
          std::clamp(q + (stop.end().p - q) * 2.0 * u01(rng), l.lower_rad[i], l.upper_rad[i]);
      start.q[i] = q;
      start.qd[i] = v;
      start.qdd[i] = a;
      target[i] = t;
      AxisProfile fastest;
      if (plan_axis_fastest(al, {q, v, a}, t, {l.lower_rad[i], l.upper_rad[i]}, fastest) ==
          ScurveStatus::ok) {
        slowest = std::max(slowest, fastest.duration_s());
      }
    }
    Trajectory traj;
    if (plan_ptp(l, start, target, PtpOptions{}, traj) != PlanStatus::ok) {
      continue;
    }
    ++planned;
    EXPECT_GE(traj.duration_s(), slowest * (1.0 - 1e-9));
    const double ratio = traj.duration_s() / slowest;
    worst = std::max(worst, ratio);
    longer += ratio > 1.001 ? 1 : 0;
  }
  std::printf(
      "near-target moving starts %d: planned %d, longer than the slowest axis by > 0.1%% "
      "%d, worst ratio %.4f\n",
      n_cases, planned, longer, worst);
  EXPECT_GT(planned, n_cases * 9 / 10);
  EXPECT_LE(longer, planned / 100);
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
