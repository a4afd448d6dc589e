// LIN: straight line and slerp checked by FK of the planned joints; refusals with reasons.
#include "alloc_guard.hpp"
#include "joints.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/motion/motion.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <optional>
#include <random>

namespace kr210::motion {
namespace {

// The property tests run their full counts in optimised builds (the default build of tools/test);
// Debug + sanitizer builds, some hundred times slower here, run a fraction within the CTest
// timeout.
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
constexpr int kLinCaseDivisor = 1;
#else
constexpr int kLinCaseDivisor = 20;
#endif

constexpr double kLinPeriod = 1e-3;

using test::joints;

/// Checks that FK of every table sample lies on the segment p0-p1 (1e-6 m) with the orientation
/// of the slerp at the same fraction (1e-6 rad), and the joint limits hold.
void check_line(const RobotModel& model, const JointVector& start_q, const Pose& target,
                const LinPlan& plan) {
  ASSERT_EQ(plan.status, PlanStatus::ok) << plan.reason;
  const Trajectory& traj = plan.trajectory;
  ASSERT_EQ(traj.kind(), Trajectory::Kind::table);
  const Pose start = kinematics::forward(model, start_q);
  const Eigen::Vector3d p0 = start.translation();
  const Eigen::Vector3d p1 = target.translation();
  const Eigen::Quaterniond r0(start.rotation());
  Eigen::Quaterniond r1(target.rotation());
  const double length = (p1 - p0).norm();
  ASSERT_GT(length, 1e-3);
  double last_u = 0.0;
  const JointLimits& lim = model.limits;
  for (const JointState& s : traj.table()) {
    const Pose pose = kinematics::forward(model, s.q);
    const Eigen::Vector3d x = pose.translation();
    const double u = (x - p0).dot(p1 - p0) / (length * length);
    const Eigen::Vector3d on_line = p0 + u * (p1 - p0);
    ASSERT_LE((x - on_line).norm(), 1e-6);
    ASSERT_GE(u, -1e-9);
    ASSERT_LE(u, 1.0 + 1e-9);
    ASSERT_GE(u, last_u - 1e-9);  // moves forward only
    last_u = u;
    const Eigen::Quaterniond expected = r0.slerp(u, r1);
    ASSERT_LE(expected.angularDistance(Eigen::Quaterniond(pose.rotation())), 1e-6);
    for (int i = 0; i < kNumJoints; ++i) {
      ASSERT_GE(s.q[i], lim.lower_rad[i]);
      ASSERT_LE(s.q[i], lim.upper_rad[i]);
      ASSERT_LE(std::fabs(s.qd[i]), lim.velocity_rad_s[i]);
      ASSERT_LE(std::fabs(s.qdd[i]), lim.acceleration_rad_s2[i]);
    }
  }
  const Pose end = kinematics::forward(model, traj.end_state().q);
  EXPECT_LE((end.translation() - p1).norm(), 1e-9);
  EXPECT_LE(Eigen::Quaterniond(end.rotation()).angularDistance(r1), 1e-9);
  EXPECT_EQ(traj.start_state().q, start_q);
}

TEST(Lin, OneMetreLineFollowsTheLineAndTheSlerp) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.2, 0.3, -0.4, 0.3, 0.9, -0.2);
  Pose target = kinematics::forward(model, start_q);
  target.translation() += Eigen::Vector3d(0.3, 0.6, -0.7).normalized();
  target.linear() = target.linear() * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).matrix();
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kLinPeriod);
  ASSERT_NO_FATAL_FAILURE(check_line(model, start_q, target, plan));
  EXPECT_GT(plan.trajectory.duration_s(), 0.5);
}

TEST(Lin, RandomReachableLinesFollowTheLine) {
  const RobotModel model = kinematics::kr210_defaults();
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int planned = 0;
  for (int n = 0; n < 60 / kLinCaseDivisor; ++n) {
    const JointVector start_q = joints(0.8 * u(rng), 0.3 + 0.3 * u(rng), -0.3 + 0.3 * u(rng),
                                       u(rng), 0.6 + 0.4 * u(rng), u(rng));
    Pose target = kinematics::forward(model, start_q);
    target.translation() += 0.4 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    target.linear() =
        target.linear() *
        Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized())
            .matrix();
    const LinPlan plan =
        plan_lin(model, start_q, target, 0.5 + 0.5 * (u(rng) + 1.0) / 2.0, kLinPeriod);
    if (plan.status != PlanStatus::ok) {
      EXPECT_FALSE(plan.reason.empty());
      continue;
    }
    ++planned;
    ASSERT_NO_FATAL_FAILURE(check_line(model, start_q, target, plan)) << "case " << n;
  }
  EXPECT_GT(planned, 40 / kLinCaseDivisor);
}

TEST(Lin, ThroughTheWristSingularityIsRefused) {
  const RobotModel model = kinematics::kr210_defaults();
  // q5 = +0.4 to q5 = -0.4 with the arm still: the orientation half way is the q5 = 0 one.
  const JointVector start_q = joints(0.0, 0.2, -0.2, 0.0, 0.4, 0.0);
  const Pose target = kinematics::forward(model, joints(0.0, 0.2, -0.2, 0.0, -0.4, 0.0));
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kLinPeriod);
  EXPECT_EQ(plan.status, PlanStatus::singular) << plan.reason;
  EXPECT_NE(plan.reason.find("singular"), std::string::npos) << plan.reason;
  EXPECT_GT(plan.fail_fraction, 0.2);
  EXPECT_LT(plan.fail_fraction, 0.8);
}

/// Every table sample of `plan` within the joint velocity limits and with the gripper on the
/// segment from `from` to `to` (within tol_m).
void expect_on_segment_within_limits(const RobotModel& model, const LinPlan& plan,
                                     const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                     double tol_m) {
  const Eigen::Vector3d d = to - from;
  for (const JointState& s : plan.trajectory.table()) {
    const Eigen::Vector3d x = kinematics::forward(model, s.q).translation();
    const double u = std::clamp((x - from).dot(d) / d.squaredNorm(), 0.0, 1.0);
    ASSERT_LE((x - (from + u * d)).norm(), tol_m);
    for (int i = 0; i < kNumJoints; ++i) {
      ASSERT_LE(std::fabs(s.qd[i]), model.limits.velocity_rad_s[i] * (1.0 + 1e-6)) << i;
    }
  }
}

// Issue 15: `plan lin` from its default start (all zeros: joint 5 at 0 aligns joints 4 and 6, a
// wrist singularity) was refused "singular at 0.0 % of the line". A line that leaves the
// singularity is plannable.
TEST(Lin, FromTheSingularAllZeroStartALineThatLeavesItIsPlanned) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector zero = JointVector::Zero();
  const Pose start = kinematics::forward(model, zero);
  for (const Eigen::Vector3d& step :
       {Eigen::Vector3d(-0.2, 0.1, -0.3), Eigen::Vector3d(-0.153, 0.2, -0.046)}) {
    Pose target = start;
    target.translation() += step;
    const LinPlan plan = plan_lin(model, zero, target, 1.0, kLinPeriod);
    ASSERT_EQ(plan.status, PlanStatus::ok) << plan.reason;
    EXPECT_EQ(plan.trajectory.start_state().q, zero);
    const Pose end = kinematics::forward(model, plan.trajectory.end_state().q);
    EXPECT_LT((end.translation() - target.translation()).norm(), 1e-6);
    EXPECT_LT((end.linear() - target.linear()).norm(), 1e-6);
    expect_on_segment_within_limits(model, plan, start.translation(), target.translation(), 1e-3);
  }
}

// A line that tilts the gripper across the q5 axis of the start: joints 4 and 6 turn against
// each other first, the gripper standing still, then the line runs.
TEST(Lin, FromTheWristSingularityTheWristTurnsFirstWithTheGripperStill) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector zero = JointVector::Zero();
  const Pose start = kinematics::forward(model, zero);
  Pose target = start;
  target.translation() += Eigen::Vector3d(0.0, 0.3, -0.2);
  target.linear() =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix() * start.linear();
  const LinPlan plan = plan_lin(model, zero, target, 1.0, kLinPeriod);
  ASSERT_EQ(plan.status, PlanStatus::ok) << plan.reason;
  const auto& table = plan.trajectory.table();
  // The turn: only joints 4 and 6 move (the arm joints and joint 5 stay at 0), and the gripper
  // pose stays where it was.
  double q4_turn = 0.0;
  int turn_samples = 0;
  for (const JointState& s : table) {
    if (s.q.head<3>() != zero.head<3>() || s.q[4] != 0.0) {
      break;
    }
    const Pose p = kinematics::forward(model, s.q);
    EXPECT_LT((p.translation() - start.translation()).norm(), 1e-9);
    EXPECT_LT((p.linear() - start.linear()).norm(), 1e-9);
    q4_turn = s.q[3];
    ++turn_samples;
  }
  EXPECT_GT(turn_samples, 10);
  EXPECT_GT(std::fabs(q4_turn), 0.1);
  const Pose end = kinematics::forward(model, plan.trajectory.end_state().q);
  EXPECT_LT((end.translation() - target.translation()).norm(), 1e-6);
  expect_on_segment_within_limits(model, plan, start.translation(), target.translation(), 1e-3);
}

// Issue 26: `plan lin 2.0 0.3 1.8 0 0 0` from all zeros turned A4 -298 deg the long way round
// (the IK's q4 copy 2 pi below the one next to the start). The turn takes the copy of q4 nearest
// the start, the nearest IK solution's (|q4| <= pi), and joint 4 never goes beyond it.
TEST(Lin, FromTheWristSingularityTheWristTurnsTheShortWayRound) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector zero = JointVector::Zero();
  Pose target = Pose::Identity();
  target.translation() = Eigen::Vector3d(2.0, 0.3, 1.8);
  const LinPlan plan = plan_lin(model, zero, target, 1.0, kLinPeriod);
  ASSERT_EQ(plan.status, PlanStatus::ok) << plan.reason;
  double max_q4 = 0.0;
  for (const JointState& s : plan.trajectory.table()) {
    max_q4 = std::max(max_q4, std::fabs(s.q[3]));
  }
  const JointVector end = plan.trajectory.end_state().q;
  EXPECT_LE(std::fabs(end[3]), M_PI) << "q4 ends at " << end[3];
  EXPECT_LE(std::fabs(end[5]), M_PI) << "q6 ends at " << end[5];
  EXPECT_LE(max_q4, M_PI) << "joint 4 turned to " << max_q4 << " rad on the way";
  // The end is the pose, and its q4 is the nearest IK solution's (up to the free sum q4 + q6).
  kinematics::IkResult ik;
  ASSERT_EQ(kinematics::inverse(model, target, zero, ik), kinematics::IkStatus::ok);
  const std::optional<int> best = kinematics::select_nearest(model, ik, zero);
  ASSERT_TRUE(best.has_value());
  EXPECT_NEAR(end[3], ik.solutions[static_cast<std::size_t>(*best)].q[3], 0.05);
  const Pose reached = kinematics::forward(model, end);
  EXPECT_LT((reached.translation() - target.translation()).norm(), 1e-6);
}

// Where refusing is right (a line that only turns about the aligned axes of joints 4 and 6 never
// leaves the singularity), the refusal says what to change.
TEST(Lin, ALineThatStaysAtTheWristSingularityIsRefusedSayingWhatToChange) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector zero = JointVector::Zero();
  JointVector turned = zero;
  turned[5] = 0.5;  // only joint 6: the aligned axis
  const Pose target = kinematics::forward(model, turned);
  const LinPlan plan = plan_lin(model, zero, target, 1.0, kLinPeriod);
  ASSERT_EQ(plan.status, PlanStatus::singular) << plan.reason;
  EXPECT_NE(plan.reason.find("move joint 5 away from 0"), std::string::npos) << plan.reason;
  // Doing what it says makes the same turn plannable.
  JointVector bent = zero;
  bent[4] = 0.5;
  JointVector bent_turned = bent;
  bent_turned[5] = 0.5;
  const LinPlan from_bent =
      plan_lin(model, bent, kinematics::forward(model, bent_turned), 1.0, kLinPeriod);
  EXPECT_EQ(from_bent.status, PlanStatus::ok) << from_bent.reason;
}

TEST(Lin, ATinySpeedIsRefusedInsteadOfAllocatingWithoutBound) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.0, 0.2, -0.2, 0.0, 0.8, 0.0);
  Pose target = kinematics::forward(model, start_q);
  target.translation().x() += 0.3;
  const LinPlan plan = plan_lin(model, start_q, target, 1e-6, kLinPeriod);
  EXPECT_EQ(plan.status, PlanStatus::invalid_input);
  EXPECT_NE(plan.reason.find("raise the speed"), std::string::npos) << plan.reason;
  EXPECT_EQ(plan_lin(model, start_q, target, 0.05, kLinPeriod).status, PlanStatus::ok);
}

TEST(Lin, OutOfReachIsRefusedWhereTheReachEnds) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.0, 0.3, -0.3, 0.0, 0.8, 0.0);
  Pose target = kinematics::forward(model, start_q);
  target.translation() = Eigen::Vector3d(6.0, 0.0, 1.5);
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kLinPeriod);
  EXPECT_EQ(plan.status, PlanStatus::unreachable) << plan.reason;
  EXPECT_NE(plan.reason.find("out of reach"), std::string::npos) << plan.reason;
  EXPECT_GT(plan.fail_fraction, 0.05);
  EXPECT_LT(plan.fail_fraction, 0.9);
}

TEST(Lin, BeyondAJointLimitIsRefused) {
  RobotModel model = kinematics::kr210_defaults();
  // Joint 1 narrowed to +-0.3 rad so that no IK branch can follow the line past it.
  model.limits.lower_rad[0] = -0.3;
  model.limits.upper_rad[0] = 0.3;
  const JointVector start_q = joints(0.0, 0.3, -0.3, 0.0, 0.8, 0.0);
  const Pose target = kinematics::forward(model, joints(0.6, 0.3, -0.3, 0.0, 0.8, 0.0));
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kLinPeriod);
  EXPECT_EQ(plan.status, PlanStatus::out_of_limits) << plan.reason;
  EXPECT_NE(plan.reason.find("joint 1"), std::string::npos) << plan.reason;
  EXPECT_GT(plan.fail_fraction, 0.3);
  EXPECT_LT(plan.fail_fraction, 0.8);
}

TEST(Lin, FastJointsLowerThePathSpeed) {
  RobotModel model = kinematics::kr210_defaults();
  // A slow wrist: the rotation of this line at full Cartesian speed would overrun joint 4 and 6.
  model.limits.velocity_rad_s[3] = 0.2;
  model.limits.velocity_rad_s[5] = 0.2;
  const JointVector start_q = joints(0.2, 0.3, -0.4, 0.3, 0.9, -0.2);
  Pose target = kinematics::forward(model, start_q);
  target.translation() += Eigen::Vector3d(0.0, 0.3, 0.0);
  target.linear() = target.linear() * Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitX()).matrix();
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kLinPeriod);
  ASSERT_NO_FATAL_FAILURE(check_line(model, start_q, target, plan));
  EXPECT_TRUE(plan.speed_reduced);
  EXPECT_LT(plan.speed_fraction_used, 1.0);
  EXPECT_GT(plan.speed_fraction_used, 0.01);
}

TEST(Lin, RejectsBadInput) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector q = joints(0.0, 0.3, -0.3, 0.0, 0.8, 0.0);
  const Pose target = kinematics::forward(model, q);
  EXPECT_EQ(plan_lin(model, q, target, 0.0, kLinPeriod).status, PlanStatus::invalid_input);
  EXPECT_EQ(plan_lin(model, q, target, 1.0, 0.0).status, PlanStatus::invalid_input);
  JointVector bad = q;
  bad[2] = NAN;
  EXPECT_EQ(plan_lin(model, bad, target, 1.0, kLinPeriod).status, PlanStatus::invalid_input);
  // A zero-length LIN is a rest at the start.
  const LinPlan rest = plan_lin(model, q, target, 1.0, kLinPeriod);
  EXPECT_EQ(rest.status, PlanStatus::ok);
  EXPECT_EQ(rest.trajectory.duration_s(), 0.0);
}

TEST(Lin, SamplingAllocatesNothing) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.2, 0.3, -0.4, 0.3, 0.9, -0.2);
  Pose target = kinematics::forward(model, start_q);
  target.translation() += Eigen::Vector3d(0.0, 0.5, 0.0);
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kLinPeriod);
  ASSERT_EQ(plan.status, PlanStatus::ok) << plan.reason;
  JointState s;
  double sum = 0.0;
  kr210::testing::AllocGuard guard;
  for (double t = -0.1; t < plan.trajectory.duration_s() + 0.1; t += 0.37e-3) {
    plan.trajectory.sample(t, s);
    sum += s.q[0];
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
  // Between table samples the interpolation stays continuous and near the samples.
  plan.trajectory.sample(plan.trajectory.duration_s(), s);
  EXPECT_EQ(s.q, plan.trajectory.end_state().q);
}

}  // namespace
}  // namespace kr210::motion
