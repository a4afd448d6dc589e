// The ODE backend on its own: joint-space commands, following error, gravity, the gripper.
#include "kr210/sim_backend/sim.hpp"

#include "../support/alloc_guard.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/motion/trajectory.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

namespace {

using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

using kr210::hal::JointVector;
using kr210::hal::ReturnType;
using namespace std::chrono_literals;

void cycles(kr210::sim::SimBackend& sim, int n) {
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(sim.read(i * 1ms, 1ms), ReturnType::ok);
    ASSERT_EQ(sim.write(i * 1ms, 1ms), ReturnType::ok);
  }
  ASSERT_EQ(sim.read(n * 1ms, 1ms), ReturnType::ok);
}

// Follows a PTP; returns the largest |measured - last commanded| during the move and after.
double follow_ptp(kr210::sim::SimBackend& sim, const JointVector& target, double speed) {
  kr210::motion::JointState start;
  start.q = sim.state().position_rad;
  kr210::motion::Trajectory trajectory;
  EXPECT_EQ(kr210::motion::plan_ptp(robot().model.limits, start, target, speed, trajectory),
            kr210::motion::PlanStatus::ok);
  double max_error = 0.0;
  const int n = static_cast<int>(trajectory.duration_s() * 1000) + 500;
  kr210::motion::JointState sample;
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(sim.read(i * 1ms, 1ms), ReturnType::ok);
    max_error = std::max(
        max_error, (sim.state().position_rad - sim.command().position_rad).cwiseAbs().maxCoeff());
    trajectory.sample(i * 1e-3, sample);
    sim.command().position_rad = sample.q;
    sim.command().velocity_ff_rad_s = sample.qd;
    EXPECT_EQ(sim.write(i * 1ms, 1ms), ReturnType::ok);
  }
  EXPECT_EQ(sim.read(n * 1ms, 1ms), ReturnType::ok);
  return max_error;
}

TEST(SimWorldSim, HoldsHomeAgainstGravity) {
  kr210::sim::SimBackend sim(robot(), scene(), {});
  ASSERT_TRUE(sim.configure().ok);
  ASSERT_TRUE(sim.activate().ok);
  const JointVector home = sim.state().position_rad;
  EXPECT_LT((home - scene().task.home_joints_rad).cwiseAbs().maxCoeff(), 1e-9);
  cycles(sim, 2000);
  EXPECT_LT((sim.state().position_rad - home).cwiseAbs().maxCoeff(), 1e-3);
  // The drives carry the arm's weight: joint 2 and 3 torques are far from zero.
  EXPECT_GT(std::abs(sim.state().effort_nm[1]), 100.0);
  EXPECT_EQ(sim.stats().saturated_steps, 0);
}

TEST(SimWorldSim, ArmSagsWhenTheDrivesAreTooWeak) {
  // The measurement comes from the physics: with the URDF's 300 N m the drives cannot hold the
  // forearm level against gravity (about 500 N m at joints 2 and 3).
  auto weak = scene();
  weak.physics.effort_scale = 1.0;
  kr210::sim::SimBackend sim(robot(), weak, {});
  ASSERT_TRUE(sim.configure().ok);
  ASSERT_TRUE(sim.activate().ok);
  cycles(sim, 1000);
  EXPECT_GT((sim.state().position_rad - weak.task.home_joints_rad).cwiseAbs().maxCoeff(), 0.1);
  EXPECT_GT(sim.stats().saturated_steps, 0);
}

TEST(SimWorldSim, FollowsFullSpeedJointMovesClosely) {
  kr210::sim::SimBackend sim(robot(), scene(), {});
  ASSERT_TRUE(sim.configure().ok);
  ASSERT_TRUE(sim.activate().ok);
  JointVector far;
  // Beyond +-pi on no joint, large on all; swung away from the shelf (which the gripper would
  // hit leaning forward) and from the bin.
  far << -1.6, -0.4, -1.2, 2.5, 1.5, 3.0;
  EXPECT_LT(follow_ptp(sim, far, 1.0), 0.01);
  EXPECT_LT((sim.state().position_rad - far).cwiseAbs().maxCoeff(), 1e-3);
  JointVector wrapped;
  wrapped << -3.1, 0.2, -3.4, -5.0, -1.0, 5.5;  // joints 1, 3, 4, 6 past +-pi: multi-turn angles
  EXPECT_LT(follow_ptp(sim, wrapped, 1.0), 0.01);
  EXPECT_LT((sim.state().position_rad - wrapped).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(sim.stats().saturated_steps, 0);
  EXPECT_EQ(sim.stats().collision_events, 0)
      << sim.collision().part.data() << " with " << sim.collision().other.data();
}

TEST(SimWorldSim, GripperClosesOnNothingAndReportsNotHolding) {
  kr210::sim::SimBackend sim(robot(), scene(), {});  // no cylinder
  ASSERT_TRUE(sim.configure().ok);
  ASSERT_TRUE(sim.activate().ok);
  const auto& g = robot().gripper;
  EXPECT_NEAR(sim.gripper_state().opening_m, g.gap_at_zero_m - 2 * g.open_command_m, 1e-6);
  sim.gripper_command().action = kr210::hal::GripperAction::close;
  cycles(sim, 2);
  EXPECT_FALSE(sim.gripper_state().done);  // accepted: moving
  cycles(sim, 1500);
  EXPECT_TRUE(sim.gripper_state().done);
  EXPECT_FALSE(sim.gripper_state().holding);
  EXPECT_NEAR(sim.gripper_state().opening_m, g.gap_at_zero_m - 2 * g.close_command_m, 5e-4);
}

TEST(SimWorldSim, CycleAllocatesNothing) {
  kr210::sim::SimOptions options;
  options.object_position_m = scene().target.spawn_locations_m[1];
  kr210::sim::SimBackend sim(robot(), scene(), options);
  ASSERT_TRUE(sim.configure().ok);
  ASSERT_TRUE(sim.activate().ok);
  cycles(sim, 100);  // ODE sizes its step arena in the first steps
  kr210::testing::AllocGuard guard;
  for (int i = 0; i < 1000; ++i) {
    (void)sim.read(i * 1ms, 1ms);
    sim.command().position_rad[0] = 0.3 * i * 1e-3;
    (void)sim.write(i * 1ms, 1ms);
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
