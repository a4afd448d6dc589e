// The FCL checker over the config's collision model: known free and colliding poses, self
// pairs, the held object, obstacles, agreement of its three queries, FK of the shapes, no
// allocation per query, and agreement with the pick-and-place's gripper clearance check.
#include "kr210/collision/collision.hpp"

#include "../support/alloc_guard.hpp"
#include "kr210/config/collision_model.hpp"
#include "kr210/control/pick_place.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

namespace {

using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

using kr210::collision::Checker;
using kr210::collision::Contact;
using kr210::collision::JointVector;
using kr210::collision::Pose;
using kr210::collision::World;

constexpr double kDeg = std::numbers::pi / 180.0;

std::string obstacle_scene_path() {
  return std::string(KR210_SOURCE_DIR) + "/config/scene_obstacles.yaml";
}

JointVector deg(double a, double b, double c, double d, double e, double f) {
  return (JointVector() << a, b, c, d, e, f).finished() * kDeg;
}

double open_gap() {
  return robot().gripper.gap_at_zero_m - 2.0 * robot().gripper.open_command_m;
}

// The held cylinder as the task grasps it: its centre 0.15 m ahead of gripper_link.
Pose held_pose() {
  Pose pose = Pose::Identity();
  pose.translation() = -scene().task.grasp_offset_m;
  return pose;
}

JointVector random_q(std::mt19937& rng) {
  const auto& limits = robot().model.limits;
  JointVector q;
  for (int j = 0; j < 6; ++j) {
    q[j] = std::uniform_real_distribution<double>(limits.lower_rad[j], limits.upper_rad[j])(rng);
  }
  return q;
}

TEST(CollisionChecker, HomeIsFreeWithTheTaskClearance) {
  const World world(robot(), scene());
  Checker checker(world);
  const JointVector home = scene().task.home_joints_rad;
  EXPECT_TRUE(checker.is_free(home, open_gap(), nullptr, scene().task.clearance_m));
  EXPECT_TRUE(checker.is_free(home, open_gap(), nullptr, 0.0));
  const Contact nearest = checker.distance(home, open_gap(), nullptr);
  EXPECT_FALSE(nearest.collides);
  // The nearest pair at home: link_4's box ends at x 0.323 + 0.647 / 2 in its frame, link_6's
  // disc starts at 0.54 + 0.193.
  EXPECT_STREQ(nearest.part, "link_4");
  EXPECT_STREQ(nearest.other, "link_6");
  EXPECT_NEAR(nearest.distance_m, 0.733 - (0.323 + 0.647 / 2), 1e-6);
}

TEST(CollisionChecker, ForearmDrivenIntoTheLowestBoardCollidesNamingBoth) {
  const World world(robot(), scene());
  Checker checker(world);
  // Shoulder far forward, forearm level: link_3 reaches x 2.53 at the height of board 1.
  const JointVector q = deg(0, 80, -80, 0, 0, 0);
  const Contact c = checker.check(q, open_gap(), nullptr, 0.0);
  ASSERT_TRUE(c.collides);
  EXPECT_STREQ(c.part, "link_3");
  EXPECT_STREQ(c.other, "shelf.board_1");
  EXPECT_FALSE(checker.is_free(q, open_gap(), nullptr, 0.0));
  const Contact d = checker.distance(q, open_gap(), nullptr);
  EXPECT_TRUE(d.collides);
  EXPECT_LT(d.distance_m, 0.0);
  // Raised a little less far forward, everything clears the board by a few centimetres.
  const JointVector clear = deg(0, 45, -5, 0, 0, 0);
  EXPECT_TRUE(checker.is_free(clear, open_gap(), nullptr, 0.01));
  EXPECT_FALSE(checker.is_free(clear, open_gap(), nullptr, 0.02));  // link_4 is 0.0166 m away
  EXPECT_STREQ(checker.check(clear, open_gap(), nullptr, 0.02).part, "link_4");
}

TEST(CollisionChecker, SelfCollisionPairs) {
  const World world(robot(), scene());
  Checker checker(world);
  // Wrist bent to its limit: link_6's disc swings into link_4 (the meshes touch at 124.5 deg;
  // the box and the disc from about 118 deg).
  JointVector q = deg(0, -17, 0, 0, 125, 0);
  Contact c = checker.check(q, open_gap(), nullptr, 0.0);
  ASSERT_TRUE(c.collides);
  EXPECT_STREQ(c.part, "link_4");
  EXPECT_STREQ(c.other, "link_6");
  q[4] = 100.0 * kDeg;
  EXPECT_TRUE(checker.is_free(q, open_gap(), nullptr, 0.0));
  // Fingers closed past each other (an opening below zero).
  c = checker.check(JointVector::Zero(), -0.002, nullptr, 0.0);
  ASSERT_TRUE(c.collides);
  EXPECT_STREQ(c.part, "finger_right");
  EXPECT_STREQ(c.other, "finger_left");
  EXPECT_TRUE(checker.is_free(JointVector::Zero(), 0.08, nullptr, 0.0));
  // collision.md's above-floor contact of the folded arm: link_4 deep in base_link.
  const Contact nearest = checker.distance(deg(-168, 61, 64, 302, 124, -338), open_gap(), nullptr);
  EXPECT_STREQ(nearest.part, "base_link");
  EXPECT_STREQ(nearest.other, "link_4");
  EXPECT_LT(nearest.distance_m, -0.1);
}

TEST(CollisionChecker, HeldObjectIsCheckedAgainstTheSceneButNotTheFingers) {
  const World world(robot(), scene());
  Checker checker(world);
  const Pose held = held_pose();
  const double closed = 2.0 * scene().target.radius_m;
  EXPECT_TRUE(checker.is_free(JointVector::Zero(), closed, &held, 0.01));
  // The gripper lowered until the hanging cylinder's bottom goes into the floor.
  Pose low = held;
  low.translation().z() -= 2.0;
  const Contact c = checker.check(JointVector::Zero(), closed, &low, 0.0);
  ASSERT_TRUE(c.collides);
  EXPECT_STREQ(c.part, "held_object");
  EXPECT_STREQ(c.other, "floor");
  // An object pulled back into the wrist meets the wrist's links (link_4's box first).
  Pose in_wrist = Pose::Identity();
  in_wrist.translation().x() = -0.2;
  const Contact w = checker.check(JointVector::Zero(), closed, &in_wrist, 0.0);
  ASSERT_TRUE(w.collides);
  EXPECT_STREQ(w.part, "held_object");
  EXPECT_TRUE(std::string(w.other).starts_with("link_")) << w.other;
}

TEST(CollisionChecker, ObstaclesOfTheSceneAreNamed) {
  const auto obstacles = kr210::config::load_scene(obstacle_scene_path());
  ASSERT_EQ(obstacles.obstacles.size(), 3u);
  const World world(robot(), obstacles);
  bool pillar = false;
  for (int i = 0; i < world.scene_shape_count(); ++i) {
    pillar = pillar || world.scene_shape_name(i) == "obstacle.pillar";
  }
  EXPECT_TRUE(pillar);
  Checker checker(world);
  // Swung towards the pillar at (0.9, 1.5) and bent down: the forearm meets it.
  const JointVector toward = deg(std::atan2(1.5, 0.9) / kDeg, 40, 10, 0, 0, 0);
  const Contact c = checker.check(toward, open_gap(), nullptr, 0.0);
  ASSERT_TRUE(c.collides);
  EXPECT_STREQ(c.other, "obstacle.pillar");
  // The same pose in the scene without obstacles is free.
  const World plain(robot(), scene());
  Checker plain_checker(plain);
  EXPECT_TRUE(plain_checker.is_free(toward, open_gap(), nullptr, 0.0));
  // Home stays free with the obstacles.
  EXPECT_TRUE(checker.is_free(JointVector::Zero(), open_gap(), nullptr, 0.01));
}

TEST(CollisionChecker, ObstacleSceneIsTheDefaultSceneWithObstacles) {
  auto text = [](const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  const std::string plain = text(kr210::config::default_scene_path());
  std::string extra = text(obstacle_scene_path());
  extra = extra.substr(extra.find("# The simulated world"));
  const std::string marker = "\n# Extra static obstacles";
  ASSERT_NE(plain.find(marker), std::string::npos);
  ASSERT_NE(extra.find(marker), std::string::npos);
  EXPECT_EQ(plain.substr(0, plain.find(marker)), extra.substr(0, extra.find(marker)))
      << "config/scene_obstacles.yaml has drifted from config/scene.yaml";
}

TEST(CollisionChecker, ShapeFramesFollowTheForwardKinematics) {
  // The gripper shape is centred on gripper_link, so its pose is the FK of the DH table.
  const auto shapes = kr210::config::robot_shapes(robot());
  std::mt19937 rng(17);
  std::array<Pose, kr210::config::kRobotParts> poses;
  for (int i = 0; i < 500; ++i) {
    const JointVector q = random_q(rng);
    kr210::config::robot_shape_poses(robot(), shapes, q, 0.0, poses);
    const kr210::kinematics::Pose fk = kr210::kinematics::forward(robot().model, q);
    const Pose& g = poses[static_cast<std::size_t>(kr210::config::RobotPart::gripper)];
    ASSERT_LT((g.translation() - fk.translation()).norm(), 1e-9) << "q " << q.transpose();
    ASSERT_LT((g.linear() - fk.linear()).norm(), 1e-9) << "q " << q.transpose();
    // The fingers 0.15 m ahead along the gripper's x, 0.0725 m to each side.
    const Pose& right = poses[static_cast<std::size_t>(kr210::config::RobotPart::finger_right)];
    ASSERT_LT((right.translation() - fk * Eigen::Vector3d(0.15, -0.0725, 0.0)).norm(), 1e-9);
  }
}

TEST(CollisionChecker, CheckIsFreeAndDistanceAgreeOnRandomPoses) {
  const World world(robot(), scene());
  Checker checker(world);
  std::mt19937 rng(42);
  int colliding = 0;
  int within_clearance = 0;
  const double clearance = 0.05;
  for (int i = 0; i < 2000; ++i) {
    const JointVector q = random_q(rng);
    const double opening = std::uniform_real_distribution<double>(0.0, 0.14)(rng);
    const Contact d = checker.distance(q, opening, nullptr);
    const Contact c0 = checker.check(q, opening, nullptr, 0.0);
    const Contact c = checker.check(q, opening, nullptr, clearance);
    ASSERT_EQ(c0.collides, d.distance_m <= 0.0) << "q " << q.transpose() << " d " << d.distance_m;
    ASSERT_EQ(checker.is_free(q, opening, nullptr, 0.0), !c0.collides);
    // FCL's GJK distance is accurate to about 1e-6 m.
    if (std::abs(d.distance_m - clearance) > 1e-5) {
      ASSERT_EQ(c.collides, d.distance_m < clearance) << "q " << q.transpose();
    }
    colliding += c0.collides ? 1 : 0;
    within_clearance += c.collides ? 1 : 0;
  }
  // Uniform poses put the arm into the floor or the shelf often, but not always.
  EXPECT_GT(colliding, 200);
  EXPECT_LT(colliding, 1900);
  EXPECT_GE(within_clearance, colliding);
}

TEST(CollisionChecker, QueriesDoNotAllocate) {
  const World world(robot(), scene());
  Checker checker(world);
  std::mt19937 rng(7);
  std::vector<JointVector> poses;
  for (int i = 0; i < 200; ++i) {
    poses.push_back(random_q(rng));
  }
  const Pose held = held_pose();
  kr210::testing::AllocGuard guard;
  int free = 0;
  std::size_t before = guard.allocations();
  for (const JointVector& q : poses) {
    free += checker.is_free(q, 0.1, &held, 0.0) ? 1 : 0;
  }
  EXPECT_EQ(guard.allocations() - before, 0u) << "is_free";
  before = guard.allocations();
  for (const JointVector& q : poses) {
    free += checker.check(q, 0.1, nullptr, 0.02).collides ? 0 : 1;
  }
  EXPECT_EQ(guard.allocations() - before, 0u) << "check with clearance";
  before = guard.allocations();
  for (const JointVector& q : poses) {
    // distance() allocates for the penetration depth only: test it where nothing penetrates.
    if (checker.is_free(q, 0.1, &held, 0.0)) {
      free += checker.distance(q, 0.1, &held).collides ? 0 : 1;
    }
  }
  EXPECT_EQ(guard.allocations() - before, 0u) << "distance";
  EXPECT_GT(free, 0);
}

// The pick-and-place plans against this checker, so its refusals must be the checker's own
// findings: a target next to an upright is refused for a gripper part near that upright, and at
// the grasp pose itself (every IK solution within limits, fingers open) the checker finds that
// part within the clearance of that upright.
TEST(CollisionChecker, AgreesWithThePickPlaceRefusalNextToAnUpright) {
  const World world(robot(), scene());
  Checker checker(world);
  const double clearance = scene().task.clearance_m;
  const Eigen::Vector3d against_upright(2.6, 0.34, 0.911);
  const auto plan = kr210::control::plan_pick_place(robot(), scene(), against_upright,
                                                    scene().task.home_joints_rad, 1.0, 0.004);
  ASSERT_FALSE(plan.ok);
  ASSERT_NE(plan.reason.find("shelf.upright"), std::string::npos) << plan.reason;
  kr210::kinematics::IkResult ik;
  ASSERT_EQ(
      kr210::kinematics::inverse(robot().model, plan.poses.grasp, scene().task.home_joints_rad, ik),
      kr210::kinematics::IkStatus::ok);
  int within_limits = 0;
  for (int i = 0; i < ik.count; ++i) {
    const auto& solution = ik.solutions[static_cast<std::size_t>(i)];
    if (!solution.within_limits) {
      continue;
    }
    ++within_limits;
    const Contact c = checker.check(solution.q, open_gap(), nullptr, clearance);
    const std::string part = c.part;
    EXPECT_TRUE(c.collides && std::string(c.other).starts_with("shelf.upright") &&
                (part == "gripper" || part.starts_with("finger")))
        << "solution " << i << ": " << (c.collides ? part + " vs " + c.other : "free") << "; "
        << plan.reason;
  }
  EXPECT_GT(within_limits, 0);
}

}  // namespace
