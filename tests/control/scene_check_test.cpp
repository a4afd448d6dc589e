// The one scene check of planned motions (control::SceneCheck): the PTP of issue 26 that ran
// finger_left into shelf board 2 is refused with the part, the object, the clearance and where
// along the path; clear motions pass; a motion from a start within the clearance is accepted
// only while it moves out; a sequence names its step.
#include "kr210/control/scene_check.hpp"

#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <string>

// A namespace of its own: the unity build puts this file beside the other control tests.
namespace kr210::control::scene_check_test {
namespace {

using testing::shipped::robot;
using testing::shipped::scene;

Carry open_gripper() {
  const auto& g = robot().gripper;
  return carry_at_opening(robot(), g.gap_at_zero_m - 2.0 * g.open_command_m);
}

Trajectory ptp(const JointVector& from, const JointVector& to, double speed = 1.0) {
  JointState start;
  start.q = from;
  Trajectory t;
  EXPECT_EQ(plan_ptp(robot().model.limits, start, to, speed, t), PlanStatus::ok);
  return t;
}

const JointVector kIssuePtp = (JointVector() << 0, 0.3, -0.3, 0, 0.8, 0).finished();

TEST(SceneCheck, TheIssuesPtpIntoTheShelfIsRefusedNamingPartObjectAndPathPosition) {
  SceneCheck check(robot(), scene());
  const JointVector home = scene().task.home_joints_rad;
  const Trajectory t = ptp(home, kIssuePtp);
  const auto hit = check.check_path(t, open_gripper());
  ASSERT_TRUE(hit.has_value()) << "the PTP into the shelf passed the check";
  EXPECT_FALSE(hit->closer);
  EXPECT_EQ(hit->contact.obstacle.rfind("shelf.", 0), 0U) << hit->contact.obstacle;
  EXPECT_FALSE(hit->contact.part.empty());
  EXPECT_DOUBLE_EQ(hit->clearance_m, scene().task.clearance_m);
  EXPECT_GT(hit->t_s, 0.0);
  EXPECT_LE(hit->t_s, t.duration_s());
  EXPECT_DOUBLE_EQ(hit->duration_s, t.duration_s());
  EXPECT_GT(hit->percent(), 0.0);
  EXPECT_LE(hit->percent(), 100.0);
  // At that sample the arm is within the clearance, and a step before it, it was not.
  JointState s;
  t.sample(hit->t_s, s);
  EXPECT_FALSE(check.is_free(s.q, open_gripper(), hit->clearance_m));
  t.sample(hit->t_s - check.step_s(), s);
  EXPECT_TRUE(check.is_free(s.q, open_gripper(), hit->clearance_m));
  const std::string line = hit->describe();
  for (const std::string& word : {hit->contact.part, hit->contact.obstacle, std::string("0.010 m"),
                                  std::string("s into the motion"), std::string("%")}) {
    EXPECT_NE(line.find(word), std::string::npos) << word << " missing from: " << line;
  }
  std::printf("[measure] %s\n", line.c_str());
}

TEST(SceneCheck, AClearMoveAndTheBareArmPass) {
  SceneCheck check(robot(), scene());
  const JointVector home = scene().task.home_joints_rad;
  // Swung round to the left and raised (clear of the shelf, the bin and itself).
  const JointVector goal = (JointVector() << 1.0, -0.35, -0.5, 1.5, 0.8, 0).finished();
  EXPECT_FALSE(check.check_path(ptp(home, goal), open_gripper()).has_value());
  // The same PTP into the shelf passes a scene without the shelf's reach: the check is the
  // scene's, not a fixed rule (the shelf moved 3 m further away).
  config::SceneConfig far = scene();
  far.shelf.front_x_m += 3.0;
  far.shelf.back_x_m += 3.0;
  SceneCheck far_check(robot(), far);
  EXPECT_FALSE(far_check.check_path(ptp(home, kIssuePtp), open_gripper()).has_value());
}

TEST(SceneCheck, FromAStartWithinTheClearanceOnlyMotionsOutAreAccepted) {
  SceneCheck check(robot(), scene());
  const JointVector home = scene().task.home_joints_rad;
  const Trajectory into = ptp(home, kIssuePtp);
  const auto hit = check.check_path(into, open_gripper());
  ASSERT_TRUE(hit.has_value());
  // Where a collision would have stopped the arm: a little further along, inside the clearance.
  JointState s;
  into.sample(std::min(into.duration_s(), hit->t_s + 0.05), s);
  const JointVector stuck = s.q;
  const Clearance c = check.clearance(stuck, open_gripper());
  ASSERT_FALSE(c.clear) << c.distance_m;
  // Back out the way it came: accepted where the start may leave; refused at its start for a
  // planner's own paths (pick-and-place).
  constexpr StartWithin kLeave = StartWithin::may_leave;
  EXPECT_FALSE(check.check_path(ptp(stuck, home, 0.1), open_gripper(), kLeave).has_value());
  const auto strict = check.check_path(ptp(stuck, home, 0.1), open_gripper());
  ASSERT_TRUE(strict.has_value());
  EXPECT_EQ(strict->t_s, 0.0);
  EXPECT_FALSE(strict->closer);
  // On into the shelf: refused as going closer, from the start's distance to a smaller one.
  const auto deeper = check.check_path(ptp(stuck, kIssuePtp, 0.1), open_gripper(), kLeave);
  ASSERT_TRUE(deeper.has_value());
  EXPECT_TRUE(deeper->closer);
  EXPECT_LT(deeper->distance_m, deeper->start_distance_m);
  EXPECT_NEAR(deeper->start_distance_m, c.distance_m, 1e-6);
  EXPECT_NE(deeper->describe().find("closer"), std::string::npos) << deeper->describe();
}

TEST(SceneCheck, ASequenceNamesTheStepThatComesTooClose) {
  SceneCheck check(robot(), scene());
  const JointVector home = scene().task.home_joints_rad;
  const JointVector left = (JointVector() << 1.0, -0.35, -0.5, 1.5, 0.8, 0).finished();
  MotionSequence seq;
  seq.add_ptp(left, Phase::user_motion);
  seq.add_ptp(home, Phase::user_motion);
  seq.add_ptp(kIssuePtp, Phase::home);
  ASSERT_TRUE(seq.plan(robot().model, home, 1.0, 1e-3).ok());
  SequenceCarries carries;
  carries.open = carries.lifting = carries.holding = open_gripper();
  const auto hit = check.check_sequence(seq, carries);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->step, 2);
  EXPECT_EQ(hit->phase, Phase::home);
  EXPECT_NE(hit->describe().find("s into the step"), std::string::npos) << hit->describe();
}

}  // namespace
}  // namespace kr210::control::scene_check_test
