// The pick-and-place task without physics: poses from the scene config, the shelf clearance
// check, the bin test, and a whole run on the loopback machine (no ground truth).
#include "kr210/control/pick_place.hpp"

#include "kr210/config/controller.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

using kr210::control::Phase;

TEST(PickPlaceTask, PosesComeFromTheTargetAndTheSceneConfig) {
  const Eigen::Vector3d target(2.6, 0.3, 1.2);
  const auto poses = kr210::control::pick_place_poses(scene(), target);
  const auto& task = scene().task;
  EXPECT_TRUE(poses.grasp.translation().isApprox(target + task.grasp_offset_m));
  EXPECT_NEAR(poses.grasp.translation().x() - poses.pregrasp.translation().x(),
              task.pregrasp_backoff_m, 1e-12);
  EXPECT_NEAR(poses.lifted.translation().z() - poses.grasp.translation().z(), task.lift_m, 1e-12);
  EXPECT_NEAR(poses.lifted.translation().x() - poses.withdrawn.translation().x(), task.withdraw_m,
              1e-12);
  EXPECT_TRUE(poses.drop.translation().isApprox(task.drop_position_m));
  EXPECT_TRUE(poses.grasp.linear().isIdentity(1e-12));

  // Another scene file moves them: nothing is a constant in the code.
  auto moved = scene();
  moved.task.grasp_offset_m = Eigen::Vector3d(-0.2, 0.0, -0.1);
  const auto other = kr210::control::pick_place_poses(moved, target);
  EXPECT_TRUE(other.grasp.translation().isApprox(target + Eigen::Vector3d(-0.2, 0.0, -0.1)));
}

TEST(PickPlaceTask, PlansTheNineSpawnLocationsClearOfTheShelf) {
  int direct = 0;
  int via = 0;
  for (const auto& target : scene().target.spawn_locations_m) {
    const auto plan = kr210::control::plan_pick_place(robot(), scene(), target,
                                                      scene().task.home_joints_rad, 1.0, 0.001);
    EXPECT_TRUE(plan.ok) << target.transpose() << ": " << plan.reason;
    // Straight to the bin unless that sweeps into the shelf; then through the via point, and the
    // plan says why the direct route was refused.
    int to_bin_steps = 0;
    for (int i = 0; i < plan.sequence.size(); ++i) {
      to_bin_steps += plan.sequence.step(i).phase == Phase::to_bin ? 1 : 0;
    }
    EXPECT_EQ(to_bin_steps, plan.waypoints[1] + 1) << target.transpose();
    EXPECT_EQ(plan.via_used, plan.waypoints[1] > 0) << target.transpose();
    if (plan.via_used) {
      ++via;
      EXPECT_NE(plan.direct_refusal.find("too close to the"), std::string::npos)
          << plan.direct_refusal;
    } else {
      ++direct;
      EXPECT_TRUE(plan.direct_refusal.empty()) << plan.direct_refusal;
    }
    // The grasp pose puts the finger centres on the cylinder axis.
    int grasp_step = -1;
    for (int i = 0; i < plan.sequence.size() && grasp_step < 0; ++i) {
      grasp_step = plan.sequence.step(i).phase == Phase::approach ? i : -1;
    }
    ASSERT_GE(grasp_step, 0);
    const auto& end = plan.sequence.step(grasp_step).trajectory.end_state();
    const auto pose = kr210::kinematics::forward(robot().model, end.q);
    const Eigen::Vector3d finger_centre =
        pose *
        (0.5 * (robot().gripper.right_finger_origin_m + robot().gripper.left_finger_origin_m));
    EXPECT_LT((finger_centre - target).norm(), 1e-3) << target.transpose();
  }
  // The far bays (y = -0.9) cannot go straight: the held cylinder or the arm would sweep
  // through the shelf or the bin's wall.
  EXPECT_GE(via, 3);
  EXPECT_EQ(direct + via, 9);
}

bool same_plan(const kr210::control::PickPlacePlan& a, const kr210::control::PickPlacePlan& b) {
  if (a.ok != b.ok || a.sequence.size() != b.sequence.size()) {
    return false;
  }
  for (int i = 0; i < a.sequence.size(); ++i) {
    const auto& x = a.sequence.step(i);
    const auto& y = b.sequence.step(i);
    if (x.kind != y.kind || x.phase != y.phase ||
        x.trajectory.duration_s() != y.trajectory.duration_s() ||
        x.trajectory.end_state().q != y.trajectory.end_state().q) {
      return false;
    }
  }
  return true;
}

TEST(PickPlaceTask, TheSameTargetGivesTheSamePlanWhatEverWasPlannedBefore) {
  // A far-bay target without the hand-made via point (at the drop itself, so it never helps):
  // its move to the bin is planned around the shelf by RRTConnect.
  auto no_via = scene();
  no_via.task.bin_via_offset_m.setZero();
  const Eigen::Vector3d target(2.7, -0.85, 1.682);
  const auto& home = scene().task.home_joints_rad;
  const auto first = kr210::control::plan_pick_place(robot(), no_via, target, home, 1.0, 0.001);
  ASSERT_TRUE(first.ok) << first.reason;
  ASSERT_TRUE(first.via_used);
  // Plans in between: a far bay (through the via point), the centre and a near top bay. Three,
  // not all nine: the property is that nothing carries over, and each plan costs seconds in the
  // unoptimised sanitizer build.
  const auto& spawns = scene().target.spawn_locations_m;
  for (const std::size_t i : {std::size_t{2}, std::size_t{4}, std::size_t{6}}) {
    ASSERT_LT(i, spawns.size());
    (void)kr210::control::plan_pick_place(robot(), scene(), spawns[i], home, 1.0, 0.001);
  }
  const auto again = kr210::control::plan_pick_place(robot(), no_via, target, home, 1.0, 0.001);
  EXPECT_TRUE(same_plan(first, again));
  // The seed is used: another one plans another path around the shelf.
  kr210::control::PickPlaceSearch other_seed;
  other_seed.seed = 12345;
  const auto other =
      kr210::control::plan_pick_place(robot(), no_via, target, home, 1.0, 0.001, other_seed);
  ASSERT_TRUE(other.ok) << other.reason;
  EXPECT_FALSE(same_plan(first, other));
}

TEST(PickPlaceTask, ADefaultApproachThatFailsIsReplacedByAnother) {
  // On the bottom board of the far bay, off its centre line: the straight approach along +x is
  // not clear (found by a scan with the full-arm check); one yawed towards the robot is.
  const Eigen::Vector3d target(2.674261706508696, -0.9699545624200255,
                               scene().shelf.board_tops_m[0] + 0.126);
  const auto plan = kr210::control::plan_pick_place(robot(), scene(), target,
                                                    scene().task.home_joints_rad, 1.0, 0.001);
  ASSERT_TRUE(plan.ok) << plan.reason;
  EXPECT_GT(plan.approaches_tried, 1);
  EXPECT_NE(plan.approach.yaw_rad, 0.0);
  // Its grasp pose is turned by that yaw, with the finger centres still on the cylinder axis.
  const Eigen::Matrix3d r = plan.poses.grasp.linear();
  EXPECT_NEAR(std::atan2(r(1, 0), r(0, 0)), plan.approach.yaw_rad, 1e-9);
  const Eigen::Vector3d fingers =
      plan.poses.grasp *
      (0.5 * (robot().gripper.right_finger_origin_m + robot().gripper.left_finger_origin_m));
  EXPECT_LT((fingers - target).norm(), 1e-9);
}

TEST(PickPlaceTask, ARefusalNamesThePhaseAndWhatWasTried) {
  // Deep in the corner of a bay: every approach's fingers reach into the upright.
  const Eigen::Vector3d target(2.6, 0.4 - 0.07, 0.911);
  const auto plan = kr210::control::plan_pick_place(robot(), scene(), target,
                                                    scene().task.home_joints_rad, 1.0, 0.001);
  ASSERT_FALSE(plan.ok);
  EXPECT_EQ(plan.failed_phase, Phase::approach) << plan.reason;
  EXPECT_NE(plan.reason.find("during approach"), std::string::npos) << plan.reason;
  EXPECT_NE(plan.reason.find("upright"), std::string::npos) << plan.reason;
  const std::string tried = "(tried " + std::to_string(plan.approaches_tried) + " approaches, " +
                            std::to_string(plan.ik_branches_tried) + " IK branches";
  EXPECT_NE(plan.reason.find(tried), std::string::npos) << plan.reason;
  EXPECT_GE(plan.approaches_tried, 5);
  EXPECT_GE(plan.ik_branches_tried, plan.approaches_tried);
}

TEST(PickPlaceTask, RandomTargetsLieInTheGraspableRegionAndDependOnTheSeedOnly) {
  const auto a = kr210::control::random_shelf_targets(scene(), 50, 3);
  const auto b = kr210::control::random_shelf_targets(scene(), 10, 3);
  const auto c = kr210::control::random_shelf_targets(scene(), 10, 4);
  ASSERT_EQ(a.size(), 50u);
  for (std::size_t i = 0; i < b.size(); ++i) {
    EXPECT_EQ(a[i], b[i]) << i;  // target i does not depend on the count
  }
  EXPECT_NE(b[0], c[0]);
  const auto bays = kr210::config::shelf_bays(scene().shelf);
  for (const auto& t : a) {
    EXPECT_GE(t.x(), 2.55);
    EXPECT_LE(t.x(), 2.75);
    bool in_a_bay = false;
    for (const auto& bay : bays) {
      const double centre = 0.5 * (bay.y_min_m + bay.y_max_m);
      in_a_bay |= std::abs(t.y() - centre) <= 0.25 &&
                  std::abs(t.z() - (bay.floor_z_m + 0.5 * scene().target.length_m)) < 0.002;
    }
    EXPECT_TRUE(in_a_bay) << t.transpose();
  }
}

TEST(PickPlaceTask, ClearanceCheckRefusesAPathThroughABoard) {
  // A target centre 3 cm above a board top: the gripper, centred on it, reaches into the board.
  const double board_top = scene().shelf.board_tops_m[1];
  const auto plan =
      kr210::control::plan_pick_place(robot(), scene(), Eigen::Vector3d(2.6, 0.0, board_top + 0.03),
                                      scene().task.home_joints_rad, 1.0, 0.001);
  EXPECT_FALSE(plan.ok);
  EXPECT_NE(plan.reason.find("board"), std::string::npos) << plan.reason;
}

TEST(PickPlaceTask, ClearanceDependsOnTheConfiguredMargin) {
  // 0.17 m from the upright face: passes with 1 cm clearance, refused with 10 cm.
  const Eigen::Vector3d target(2.6, 0.4 - 0.17, 0.911);
  const auto ok = kr210::control::plan_pick_place(robot(), scene(), target,
                                                  scene().task.home_joints_rad, 1.0, 0.001);
  EXPECT_TRUE(ok.ok) << ok.reason;
  auto strict = scene();
  strict.task.clearance_m = 0.10;
  const auto refused = kr210::control::plan_pick_place(robot(), strict, target,
                                                       strict.task.home_joints_rad, 1.0, 0.001);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.reason.find("too close to the"), std::string::npos) << refused.reason;
}

TEST(PickPlaceTask, UnreachableTargetIsRefusedWithTheFailingPhase) {
  const auto plan = kr210::control::plan_pick_place(
      robot(), scene(), Eigen::Vector3d(6.0, 0.0, 1.0), scene().task.home_joints_rad, 1.0, 0.001);
  EXPECT_FALSE(plan.ok);
  EXPECT_EQ(plan.failed_phase, Phase::to_pregrasp);
  EXPECT_NE(plan.reason.find("cannot plan to_pregrasp (unreachable)"), std::string::npos)
      << plan.reason;
  EXPECT_NE(plan.reason.find("approaches"), std::string::npos) << plan.reason;
}

TEST(PickPlaceTask, InsideBinMeansWithinTheWallsAboveTheFloor) {
  const auto& bin = scene().bin;
  const Eigen::Vector3d centre(bin.center_xy_m.x(), bin.center_xy_m.y(), bin.bottom_z_m + 0.1);
  EXPECT_TRUE(kr210::control::inside_bin(bin, centre));
  EXPECT_FALSE(kr210::control::inside_bin(
      bin, centre + Eigen::Vector3d(bin.inner_radius_m + 0.01, 0.0, 0.0)));
  EXPECT_FALSE(kr210::control::inside_bin(bin, centre + Eigen::Vector3d(0, 0, bin.height_m)));
  EXPECT_FALSE(kr210::control::inside_bin(bin, Eigen::Vector3d(2.6, 0.0, 0.911)));
}

TEST(PickPlaceTask, LoopbackRunCompletesButCannotMeasurePlacement) {
  kr210::hal::LoopbackHardware hw(scene().task.home_joints_rad);
  auto config = kr210::config::load_controller(kr210::config::default_controller_path());
  config.telemetry.enabled = false;
  kr210::control::PickPlaceOptions options;
  const auto result = kr210::control::run_pick_place(robot(), config, scene(), hw,
                                                     scene().target.spawn_locations_m[4], options);
  EXPECT_TRUE(result.sequence_done) << result.reason;
  EXPECT_FALSE(result.placement_measured);
  EXPECT_FALSE(result.placed);
  EXPECT_NE(result.reason.find("not measured"), std::string::npos);
  EXPECT_FALSE(result.object_final_m.has_value());
  // Every task phase ran, in order.
  const Phase expected[] = {Phase::to_pregrasp, Phase::approach, Phase::grasp,   Phase::lift,
                            Phase::to_bin,      Phase::release,  Phase::retreat, Phase::home};
  ASSERT_GE(result.phases.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(result.phases[i].phase, expected[i]) << i;
  }
  EXPECT_GT(result.cycle_time_s, 1.0);
}

}  // namespace
