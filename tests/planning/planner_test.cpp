// The joint-space planner against synthetic validity callbacks: a wall in joint space with one
// gap, start or goal blocked, a maze it cannot solve, and repeatability for a fixed seed.
#include "kr210/planning/planning.hpp"

#include "kr210/config/robot.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

namespace {

using kr210::testing::shipped::robot;

using kr210::planning::JointPath;
using kr210::planning::JointPlanner;
using kr210::planning::JointVector;
using kr210::planning::PathStatus;
using kr210::planning::PlannerOptions;

/// A wall at joint 1 in (-0.2, 0.2) for every q2 except a gap at q2 in (0.5, 0.7); `shrink`
/// thins the wall and widens the gap.
bool wall_shrunk(const JointVector& q, double shrink) {
  const bool in_wall = q[0] > -0.2 + shrink && q[0] < 0.2 - shrink;
  const bool in_gap = q[1] > 0.5 - shrink && q[1] < 0.7 + shrink;
  return !in_wall || in_gap;
}
bool wall_with_gap(const JointVector& q) {
  return wall_shrunk(q, 0.0);
}

JointVector joints(double q1, double q2) {
  JointVector q = JointVector::Zero();
  q[0] = q1;
  q[1] = q2;
  return q;
}

TEST(JointPlanner, StraightLineWhenItIsFree) {
  JointPlanner planner(robot().model.limits, PlannerOptions{});
  const JointPath path =
      planner.plan(joints(-1.0, 0.0), joints(1.0, 0.3), [](const JointVector&) { return true; });
  ASSERT_TRUE(path.ok());
  EXPECT_TRUE(path.direct);
  ASSERT_EQ(path.waypoints.size(), 2u);
  EXPECT_EQ(path.iterations, 0);
  // 2 rad at 0.02 rad per check, both ends included, plus the start and goal checks.
  EXPECT_EQ(path.validity_checks, 2 + 101);
}

TEST(JointPlanner, FindsTheGapAndEveryEdgeIsClear) {
  JointPlanner planner(robot().model.limits, PlannerOptions{});
  const JointVector start = joints(-1.0, 0.0);
  const JointVector goal = joints(1.0, 0.0);
  const JointPath path = planner.plan(start, goal, wall_with_gap);
  ASSERT_TRUE(path.ok()) << to_string(path.status);
  EXPECT_FALSE(path.direct);
  EXPECT_GT(path.iterations, 0);
  ASSERT_GE(path.waypoints.size(), 3u);
  EXPECT_EQ(path.waypoints.front(), start);
  EXPECT_EQ(path.waypoints.back(), goal);
  // Edges are checked every edge_step_rad (max-norm): between two checked states an edge may
  // clip a corner by less than a step, never more.
  const double step = PlannerOptions{}.edge_step_rad;
  bool through_gap = false;
  for (std::size_t i = 0; i + 1 < path.waypoints.size(); ++i) {
    const JointVector& a = path.waypoints[i];
    const JointVector& b = path.waypoints[i + 1];
    for (int k = 0; k <= 1000; ++k) {
      const JointVector q = a + (k / 1000.0) * (b - a);
      ASSERT_TRUE(wall_shrunk(q, step))
          << "edge " << i << " at " << k / 1000.0 << ": " << q.transpose();
      through_gap |= std::abs(q[0]) < 0.01;
    }
  }
  EXPECT_TRUE(through_gap);
  // Simplified: a handful of waypoints, not the tree's hundreds.
  EXPECT_LE(path.waypoints.size(), 6u);
}

TEST(JointPlanner, SameSeedSamePathWhateverRanBefore) {
  PlannerOptions options;
  options.seed = 7;
  const JointVector start = joints(-1.0, 0.0);
  const JointVector goal = joints(1.0, -0.2);
  JointPlanner first(robot().model.limits, options);
  const JointPath a = first.plan(start, goal, wall_with_gap);
  // Other plans in between, with another planner and another seed, then the same again.
  PlannerOptions other_options;
  other_options.seed = 99;
  JointPlanner other(robot().model.limits, other_options);
  const JointPath c = other.plan(start, goal, wall_with_gap);
  const JointPath b = first.plan(start, goal, wall_with_gap);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(a.waypoints.size(), b.waypoints.size());
  for (std::size_t i = 0; i < a.waypoints.size(); ++i) {
    EXPECT_EQ(a.waypoints[i], b.waypoints[i]) << i;
  }
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.validity_checks, b.validity_checks);
  // Another seed explores differently (the same path bit for bit would mean the seed is unused).
  bool differs = c.waypoints.size() != a.waypoints.size();
  for (std::size_t i = 0; !differs && i < a.waypoints.size(); ++i) {
    differs = a.waypoints[i] != c.waypoints[i];
  }
  EXPECT_TRUE(differs);
}

TEST(JointPlanner, BlockedStartOrGoalIsSaidAsSuch) {
  JointPlanner planner(robot().model.limits, PlannerOptions{});
  EXPECT_EQ(planner.plan(joints(0.0, 0.0), joints(1.0, 0.0), wall_with_gap).status,
            PathStatus::start_invalid);
  EXPECT_EQ(planner.plan(joints(-1.0, 0.0), joints(0.0, 0.0), wall_with_gap).status,
            PathStatus::goal_invalid);
  JointVector outside = joints(-1.0, 0.0);
  outside[1] = robot().model.limits.upper_rad[1] + 0.1;
  EXPECT_EQ(planner.plan(outside, joints(1.0, 0.0), wall_with_gap).status,
            PathStatus::invalid_input);
}

TEST(JointPlanner, GivesUpAfterTheIterationBudget) {
  PlannerOptions options;
  options.max_iterations = 200;
  JointPlanner planner(robot().model.limits, options);
  // A closed wall: no path exists.
  const auto closed = [](const JointVector& q) { return !(q[0] > -0.2 && q[0] < 0.2); };
  const JointPath path = planner.plan(joints(-1.0, 0.0), joints(1.0, 0.0), closed);
  EXPECT_EQ(path.status, PathStatus::not_found);
  EXPECT_EQ(path.iterations, 200);
  EXPECT_TRUE(path.waypoints.empty());
}

}  // namespace
