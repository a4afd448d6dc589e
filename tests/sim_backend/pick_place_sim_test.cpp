// The pick-and-place job end to end against the ODE world (label sim): every spawn location,
// seeded random shelf targets, refusals, a failed grasp, a slip in transit, the realtime clock.
#include "kr210/control/pick_place.hpp"
#include "kr210/sim_backend/sim.hpp"

#include "kr210/config/controller.hpp"
#include "kr210/config/scene.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <string>

namespace {

using kr210::testing::shipped::controller_config;
using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

using kr210::control::Phase;
using kr210::control::PickPlaceResult;

/// Takes the cylinder away at a loop time (the slip test).
class RemoveAt final : public kr210::control::CycleHook {
 public:
  RemoveAt(kr210::sim::SimBackend& sim, double at_s) : sim_(sim), at_s_(at_s) {}
  void on_cycle(double t_s, const kr210::hal::JointState&,
                kr210::control::JointState&) noexcept override {
    if (t_s >= at_s_) {
      sim_.remove_object();
    }
  }

 private:
  kr210::sim::SimBackend& sim_;
  double at_s_;
};

struct PickSetup {
  double gripper_force_limit_n = std::numeric_limits<double>::infinity();
  double remove_at_s = -1.0;
  bool realtime = false;
  const kr210::config::SceneConfig* scene = nullptr;  ///< default: config/scene.yaml
  std::int64_t* collision_events = nullptr;           ///< out: collisions the simulator saw
};

PickPlaceResult pick(const Eigen::Vector3d& target, const PickSetup& setup = {}) {
  kr210::sim::SimOptions options;
  options.object_position_m = target;
  options.gripper_force_limit_n = setup.gripper_force_limit_n;
  options.clock = setup.realtime ? kr210::sim::ClockMode::realtime : kr210::sim::ClockMode::stepped;
  const kr210::config::SceneConfig& world = setup.scene != nullptr ? *setup.scene : scene();
  kr210::sim::SimBackend sim(robot(), world, options);
  RemoveAt remover(sim, setup.remove_at_s);
  kr210::control::PickPlaceOptions run;
  run.realtime = setup.realtime;
  run.extra_hook = setup.remove_at_s >= 0.0 ? &remover : nullptr;
  const PickPlaceResult result =
      kr210::control::run_pick_place(robot(), controller_config(), world, sim, target, run);
  if (setup.collision_events != nullptr) {
    *setup.collision_events = sim.stats().collision_events;
  }
  return result;
}

TEST(PickPlaceSim, EverySpawnLocationIsPlacedTheSameWayThreeTimes) {
  const auto& spawns = scene().target.spawn_locations_m;
  ASSERT_EQ(spawns.size(), 9u);
  for (std::size_t i = 0; i < spawns.size(); ++i) {
    std::int64_t collisions = -1;
    PickSetup setup;
    setup.collision_events = &collisions;
    const PickPlaceResult first = pick(spawns[i], setup);
    EXPECT_TRUE(first.placed) << "target " << i + 1 << ": " << first.reason;
    // The simulator sees every link, the gripper and the fingers against the whole scene.
    EXPECT_EQ(collisions, 0) << "target " << i + 1;
    ASSERT_TRUE(first.object_final_m.has_value());
    EXPECT_TRUE(kr210::control::inside_bin(scene().bin, *first.object_final_m));
    EXPECT_LT(first.max_following_error_rad, 0.01);  // the loop's bound is 0.05 rad
    EXPECT_EQ(first.overruns, 0u);
    // Simulated time, the same on any machine: the cycle budget at 100 % speed.
    EXPECT_LE(first.cycle_time_s, 8.0) << "target " << i + 1;
    for (int run = 0; run < 2; ++run) {
      const PickPlaceResult again = pick(spawns[i]);
      EXPECT_EQ(again.placed, first.placed);
      EXPECT_EQ(again.cycles, first.cycles);
      EXPECT_EQ(again.cycle_time_s, first.cycle_time_s);
      ASSERT_TRUE(again.object_final_m.has_value());
      // Stepped ODE with a seeded solver is bit-for-bit repeatable.
      EXPECT_EQ(*again.object_final_m, *first.object_final_m) << "target " << i + 1;
    }
  }
}

// Issue 17: a pillar between the robot and the bin and a box on board 2 beside target 5
// (config/scene_obstacles.yaml). Today's scripted routes sweep link_3 and link_4 through the
// pillar on the way to the bin and home; enable this once the planner routes around the scene.
TEST(PickPlaceSim, EverySpawnLocationIsPlacedAmongExtraObstacles) {
  const auto obstacles =
      kr210::config::load_scene(std::string(KR210_SOURCE_DIR) + "/config/scene_obstacles.yaml");
  ASSERT_FALSE(obstacles.obstacles.empty());
  for (std::size_t i = 0; i < obstacles.target.spawn_locations_m.size(); ++i) {
    std::int64_t collisions = -1;
    PickSetup setup;
    setup.scene = &obstacles;
    setup.collision_events = &collisions;
    const PickPlaceResult r = pick(obstacles.target.spawn_locations_m[i], setup);
    EXPECT_TRUE(r.placed) << "target " << i + 1 << ": " << r.reason;
    EXPECT_EQ(collisions, 0) << "target " << i + 1;
  }
}

TEST(PickPlaceSim, RandomShelfTargetsArePlacedOrRefusedBeforeMotion) {
  std::mt19937 rng(20261213);
  const auto bays = kr210::config::shelf_bays(scene().shelf);
  const auto& t = scene().target;
  const auto& shelf = scene().shelf;
  std::uniform_int_distribution<std::size_t> pick_bay(0, bays.size() - 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int placed = 0;
  int refused = 0;
  for (int n = 0; n < 50; ++n) {
    const auto& bay = bays[pick_bay(rng)];
    // Anywhere the cylinder stands on the board inside the bay.
    const double x = shelf.front_x_m + t.radius_m +
                     unit(rng) * (shelf.back_x_m - shelf.front_x_m - 2 * t.radius_m);
    const double y =
        bay.y_min_m + t.radius_m + unit(rng) * (bay.y_max_m - bay.y_min_m - 2 * t.radius_m);
    const Eigen::Vector3d target(x, y, bay.floor_z_m + 0.5 * t.length_m + 0.001);
    const PickPlaceResult r = pick(target);
    if (r.refused) {
      ++refused;
      EXPECT_FALSE(r.reason.empty());
      EXPECT_EQ(r.cycle_time_s, 0.0);
      // Refused before motion: the cylinder is where it was put.
      ASSERT_TRUE(r.object_final_m.has_value());
      EXPECT_LT((*r.object_final_m - target).norm(), 0.01) << target.transpose();
    } else {
      EXPECT_TRUE(r.placed) << target.transpose() << ": " << r.reason;
      placed += r.placed ? 1 : 0;
    }
  }
  std::printf("random targets: %d placed, %d refused of 50\n", placed, refused);
  EXPECT_GT(placed, 10);  // the check must not simply refuse everything
}

TEST(PickPlaceSim, ReducedRandomCampaignFailsNothingInMotion) {
  // The campaign of `pick-place --random 40 --seed 11` (targets and planner seed), reduced from
  // 200: before the torque-aware speed, target 36 (far corner of the top board) tripped the
  // following-error check in to_bin (joint 2 at its torque limit lagged 0.050 rad), and target
  // 31's cylinder was still rolling in the bin after one settle time. About 15 s of CPU.
  constexpr int kCount = 40;
  constexpr std::uint32_t kSeed = 11;
  const auto targets = kr210::control::random_shelf_targets(scene(), kCount, kSeed);
  int placed = 0;
  int refused = 0;
  int failed = 0;
  double worst_error = 0.0;
  for (const Eigen::Vector3d& target : targets) {
    kr210::sim::SimOptions options;
    options.object_position_m = target;
    kr210::sim::SimBackend sim(robot(), scene(), options);
    kr210::control::PickPlaceOptions run;
    run.search.seed = kSeed;
    const PickPlaceResult r =
        kr210::control::run_pick_place(robot(), controller_config(), scene(), sim, target, run);
    if (r.placed) {
      ++placed;
    } else if (r.refused) {
      ++refused;
      EXPECT_NE(r.reason.find("tried"), std::string::npos) << r.reason;
    } else {
      ++failed;
      ADD_FAILURE() << "failed in motion at " << target.transpose() << ": " << r.reason;
    }
    EXPECT_EQ(sim.stats().collision_events, 0) << target.transpose();
    worst_error = std::max(worst_error, r.max_following_error_rad);
  }
  std::printf("campaign of %d: %d placed, %d refused, %d failed, max following error %.4f rad\n",
              kCount, placed, refused, failed, worst_error);
  EXPECT_EQ(failed, 0);
  EXPECT_GE(placed, kCount - 1);
  // Well within the following-error limit (0.05 rad), not just under it.
  EXPECT_LT(worst_error, 0.025);
}

TEST(PickPlaceSim, TargetOutOfReachIsRefusedBeforeMotion) {
  const Eigen::Vector3d far(4.5, 0.0, 1.0);
  const PickPlaceResult r = pick(far);
  EXPECT_TRUE(r.refused);
  EXPECT_FALSE(r.placed);
  EXPECT_NE(r.reason.find("refused before motion"), std::string::npos) << r.reason;
  EXPECT_EQ(r.cycle_time_s, 0.0);
}

TEST(PickPlaceSim, TargetAgainstAnUprightIsRefusedByTheClearanceCheck) {
  // Centre 6 cm from the upright at y = 0.4: the open gripper (0.2 m wide) cannot pass.
  const PickPlaceResult r = pick({2.6, 0.34, 0.911});
  EXPECT_TRUE(r.refused);
  EXPECT_NE(r.reason.find("too close to the shelf"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("upright"), std::string::npos) << r.reason;
}

TEST(PickPlaceSim, ZeroGripForceFailsTheGraspAndSaysSo) {
  PickSetup setup;
  setup.gripper_force_limit_n = 0.0;
  const PickPlaceResult r = pick(scene().target.spawn_locations_m[1], setup);
  EXPECT_FALSE(r.placed);
  EXPECT_FALSE(r.refused);
  EXPECT_EQ(r.failed_phase, Phase::grasp);
  EXPECT_NE(r.reason.find("grasp failed"), std::string::npos) << r.reason;
  // The cylinder never left the shelf.
  ASSERT_TRUE(r.object_final_m.has_value());
  EXPECT_LT((*r.object_final_m - scene().target.spawn_locations_m[1]).norm(), 0.02);
}

TEST(PickPlaceSim, CylinderRemovedInTransitIsReportedAsASlip) {
  // Find when the move to the bin starts in an undisturbed run, then remove the cylinder 0.3 s
  // into it.
  const Eigen::Vector3d target = scene().target.spawn_locations_m[4];
  const PickPlaceResult clean = pick(target);
  ASSERT_TRUE(clean.placed) << clean.reason;
  double to_bin_start = 0.0;
  for (const auto& phase : clean.phases) {
    if (phase.phase == Phase::to_bin) {
      break;
    }
    to_bin_start += phase.duration_s;
  }
  PickSetup setup;
  setup.remove_at_s = to_bin_start + 0.3;
  const PickPlaceResult r = pick(target, setup);
  EXPECT_FALSE(r.placed);
  EXPECT_EQ(r.failed_phase, Phase::to_bin);
  EXPECT_NE(r.reason.find("slipped"), std::string::npos) << r.reason;
}

TEST(PickPlaceSim, RealtimeClockRunsAWholePickAndPlace) {
  PickSetup setup;
  setup.realtime = true;
  const PickPlaceResult r = pick(scene().target.spawn_locations_m[4], setup);
  EXPECT_TRUE(r.placed) << r.reason;
  EXPECT_GT(r.cycles, 7000u);  // about 1 kHz over the run
  EXPECT_LT(r.max_following_error_rad, 0.05);
  std::printf("realtime: cycle %.2f s, %llu cycles, %llu overruns, max following error %.4f rad\n",
              r.cycle_time_s, static_cast<unsigned long long>(r.cycles),
              static_cast<unsigned long long>(r.overruns), r.max_following_error_rad);
}

}  // namespace
