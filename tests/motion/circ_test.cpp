// CIRC: the TCP on the circle through three points, checked by FK of the planned joints; a tool
// frame's TCP on the line and the arc; the TCP speed limit; refusals of degenerate arcs.
#include "joints.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/motion/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace kr210::motion {
namespace {

using test::joints;

constexpr double kCircPeriod = 1e-3;

/// Circumcentre of three points (independent of circ.cpp: the point equidistant from all three
/// in their plane, by a 3x3 solve).
Eigen::Vector3d circumcentre(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  Eigen::Matrix3d m;
  m.row(0) = 2.0 * (b - a).transpose();
  m.row(1) = 2.0 * (c - a).transpose();
  m.row(2) = n.transpose();
  const Eigen::Vector3d rhs(b.squaredNorm() - a.squaredNorm(), c.squaredNorm() - a.squaredNorm(),
                            n.dot(a));
  return m.fullPivLu().solve(rhs);
}

struct ArcCheck {
  double worst_radius_error_m = 0.0;
  double worst_plane_error_m = 0.0;
  double closest_to_via_m = 1e300;
};

/// Every sample's TCP (FK * tool) on the circle and in its plane, joints within limits, the end
/// at the target; returns the figures.
ArcCheck check_arc(const RobotModel& model, const JointVector& start_q, const Eigen::Vector3d& via,
                   const Pose& target, const Pose& tool, const LinPlan& plan) {
  ArcCheck out;
  EXPECT_EQ(plan.status, PlanStatus::ok) << plan.reason;
  if (plan.status != PlanStatus::ok) {
    return out;
  }
  const Eigen::Vector3d p0 = (kinematics::forward(model, start_q) * tool).translation();
  const Eigen::Vector3d p2 = target.translation();
  const Eigen::Vector3d centre = circumcentre(p0, via, p2);
  const double radius = (p0 - centre).norm();
  const Eigen::Vector3d normal = (via - p0).cross(p2 - p0).normalized();
  const JointLimits& lim = model.limits;
  for (const JointState& s : plan.trajectory.table()) {
    const Eigen::Vector3d x = (kinematics::forward(model, s.q) * tool).translation();
    out.worst_radius_error_m =
        std::max(out.worst_radius_error_m, std::abs((x - centre).norm() - radius));
    out.worst_plane_error_m = std::max(out.worst_plane_error_m, std::abs((x - centre).dot(normal)));
    out.closest_to_via_m = std::min(out.closest_to_via_m, (x - via).norm());
    for (int i = 0; i < kNumJoints; ++i) {
      EXPECT_GE(s.q[i], lim.lower_rad[i]);
      EXPECT_LE(s.q[i], lim.upper_rad[i]);
      EXPECT_LE(std::fabs(s.qd[i]), lim.velocity_rad_s[i]);
    }
  }
  const Pose end = kinematics::forward(model, plan.trajectory.end_state().q) * tool;
  EXPECT_LE((end.translation() - p2).norm(), 1e-9);
  EXPECT_LE(
      Eigen::Quaterniond(end.rotation()).angularDistance(Eigen::Quaterniond(target.rotation())),
      1e-9);
  return out;
}

TEST(Circ, ThroughThreePointsStaysOnTheCircleWithinLimits) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.2, 0.3, -0.4, 0.3, 0.9, -0.2);
  const Pose start = kinematics::forward(model, start_q);
  // A half circle of radius 0.4 m in a tilted plane, the orientation turning 0.5 rad on the way.
  const Eigen::Vector3d centre = start.translation() + Eigen::Vector3d(0.0, 0.4, 0.0);
  const Eigen::Vector3d a = (start.translation() - centre).normalized();
  const Eigen::Vector3d b = a.cross(Eigen::Vector3d(0.3, 0.2, 1.0).normalized()).normalized();
  const Eigen::Vector3d via = centre + 0.4 * (std::cos(1.2) * a + std::sin(1.2) * b);
  Pose target = start;
  target.translation() = centre + 0.4 * (std::cos(2.6) * a + std::sin(2.6) * b);
  target.linear() = start.linear() * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).matrix();
  const LinPlan plan = plan_circ(model, start_q, via, target, 1.0, kCircPeriod);
  const ArcCheck check = check_arc(model, start_q, via, target, Pose::Identity(), plan);
  EXPECT_LE(check.worst_radius_error_m, 1e-6);
  EXPECT_LE(check.worst_plane_error_m, 1e-6);
  // The arc passes the auxiliary point: within one sample's travel (at most 2 m/s * 1 ms).
  EXPECT_LE(check.closest_to_via_m, 2e-3);
  RecordProperty("worst_radius_error_m", std::to_string(check.worst_radius_error_m));
  EXPECT_GT(plan.trajectory.duration_s(), 0.5);
}

TEST(Circ, RandomArcsStayOnTheirCircles) {
  const RobotModel model = kinematics::kr210_defaults();
  std::mt19937_64 rng(2929);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int planned = 0;
  for (int n = 0; n < 12; ++n) {
    const JointVector start_q =
        joints(0.5 * unit(rng), 0.2 + 0.2 * unit(rng), -0.3 + 0.2 * unit(rng), 0.5 * unit(rng),
               0.8 + 0.3 * unit(rng), 0.5 * unit(rng));
    const Pose start = kinematics::forward(model, start_q);
    const Eigen::Vector3d via =
        start.translation() + 0.3 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    Pose target = start;
    target.translation() += 0.3 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    const LinPlan plan = plan_circ(model, start_q, via, target, 1.0, kCircPeriod);
    if (plan.status != PlanStatus::ok) {
      continue;  // some random arcs leave the workspace or reach a singularity: refused is fine
    }
    ++planned;
    const ArcCheck check = check_arc(model, start_q, via, target, Pose::Identity(), plan);
    EXPECT_LE(check.worst_radius_error_m, 1e-6) << n;
    EXPECT_LE(check.worst_plane_error_m, 1e-6) << n;
  }
  EXPECT_GE(planned, 6);
}

TEST(Circ, ToolFrameArcIsTheTcps) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.1, 0.2, -0.3, 0.4, 0.8, 0.1);
  Pose tool = Pose::Identity();
  tool.translation() = Eigen::Vector3d(0.05, 0.1, 0.25);
  tool.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).matrix();
  const Pose start = kinematics::forward(model, start_q) * tool;
  const Eigen::Vector3d via = start.translation() + Eigen::Vector3d(0.15, 0.15, 0.0);
  Pose target = start;
  target.translation() += Eigen::Vector3d(0.3, 0.0, 0.0);
  const LinPlan plan = plan_circ(model, start_q, via, target, 1.0, kCircPeriod, {}, tool);
  const ArcCheck check = check_arc(model, start_q, via, target, tool, plan);
  EXPECT_LE(check.worst_radius_error_m, 1e-6);
  EXPECT_LE(check.worst_plane_error_m, 1e-6);
}

TEST(Circ, DegenerateArcsAreRefused) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.2, 0.3, -0.4, 0.3, 0.9, -0.2);
  const Pose start = kinematics::forward(model, start_q);
  Pose target = start;
  target.translation() += Eigen::Vector3d(0.4, 0.0, 0.0);
  // On the line between start and end, at the start, at the end.
  for (const Eigen::Vector3d& via :
       {Eigen::Vector3d(start.translation() + Eigen::Vector3d(0.2, 0.0, 0.0)),
        Eigen::Vector3d(start.translation()), Eigen::Vector3d(target.translation())}) {
    const LinPlan plan = plan_circ(model, start_q, via, target, 1.0, kCircPeriod);
    EXPECT_EQ(plan.status, PlanStatus::invalid_input);
    EXPECT_NE(plan.reason.find("no circle"), std::string::npos) << plan.reason;
  }
}

TEST(Lin, SecondToolReachesThePoseWithItsTcp) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.2, 0.3, -0.4, 0.3, 0.9, -0.2);
  Pose tool = Pose::Identity();
  tool.translation() = Eigen::Vector3d(0.0, 0.0, 0.3);  // 0.3 m sideways from gripper_link
  tool.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).matrix();
  const Pose start_tcp = kinematics::forward(model, start_q) * tool;
  Pose target = start_tcp;
  target.translation() += Eigen::Vector3d(0.2, -0.3, -0.2);
  target.linear() = target.linear() * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).matrix();
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kCircPeriod, LinLimits{}, tool);
  ASSERT_EQ(plan.status, PlanStatus::ok) << plan.reason;
  const JointVector end_q = plan.trajectory.end_state().q;
  const Pose reached = kinematics::forward(model, end_q) * tool;
  EXPECT_LE((reached.translation() - target.translation()).norm(), 1e-9);
  EXPECT_LE(
      Eigen::Quaterniond(reached.rotation()).angularDistance(Eigen::Quaterniond(target.rotation())),
      1e-9);
  // The TCP, not gripper_link, moves on the line.
  const Eigen::Vector3d p0 = start_tcp.translation();
  const Eigen::Vector3d d = (target.translation() - p0).normalized();
  double off_line = 0.0;
  double gripper_off_line = 0.0;
  const Eigen::Vector3d g0 = kinematics::forward(model, start_q).translation();
  const Eigen::Vector3d gd = ((kinematics::forward(model, end_q)).translation() - g0).normalized();
  for (const JointState& s : plan.trajectory.table()) {
    const Eigen::Vector3d x = (kinematics::forward(model, s.q) * tool).translation() - p0;
    off_line = std::max(off_line, (x - x.dot(d) * d).norm());
    const Eigen::Vector3d g = kinematics::forward(model, s.q).translation() - g0;
    gripper_off_line = std::max(gripper_off_line, (g - g.dot(gd) * gd).norm());
  }
  EXPECT_LE(off_line, 1e-6);
  EXPECT_GT(gripper_off_line, 1e-3);  // the flange side swings: the tool is what is straight
  // The same target without the tool is a different joint solution.
  const LinPlan plain = plan_lin(model, start_q, target, 1.0, kCircPeriod);
  if (plain.status == PlanStatus::ok) {
    EXPECT_GT((plain.trajectory.end_state().q - end_q).norm(), 1e-3);
  }
}

TEST(Lin, TcpSpeedLimitHolds) {
  const RobotModel model = kinematics::kr210_defaults();
  const JointVector start_q = joints(0.2, 0.3, -0.4, 0.3, 0.9, -0.2);
  Pose target = kinematics::forward(model, start_q);
  target.translation() += Eigen::Vector3d(0.0, 0.5, 0.0);
  LinLimits limits;
  limits.velocity_m_s = 0.25;
  const LinPlan plan = plan_lin(model, start_q, target, 1.0, kCircPeriod, limits);
  ASSERT_EQ(plan.status, PlanStatus::ok) << plan.reason;
  const auto& table = plan.trajectory.table();
  double fastest = 0.0;
  for (std::size_t k = 1; k < table.size(); ++k) {
    const double step = (kinematics::forward(model, table[k].q).translation() -
                         kinematics::forward(model, table[k - 1].q).translation())
                            .norm();
    fastest = std::max(fastest, step / kCircPeriod);
  }
  EXPECT_LE(fastest, 0.25 * (1.0 + 1e-6));
  EXPECT_GE(fastest, 0.2);  // it does cruise near the speed asked for
  // 0.5 m at 0.25 m/s: at least 2 s.
  EXPECT_GE(plan.trajectory.duration_s(), 2.0);
}

}  // namespace
}  // namespace kr210::motion
