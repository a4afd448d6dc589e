// The ODE backend on its own: joint-space commands, following error, gravity, the gripper.
#include "kr210/sim_backend/sim.hpp"

#include "kr210/config/scene.hpp"
#include "kr210/control/trajectory.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

namespace {

using kr210::hal::JointVector;
using namespace std::chrono_literals;

kr210::config::RobotConfig test_robot() {
  return kr210::config::load_robot(kr210::config::default_robot_path());
}

kr210::config::SceneConfig scene() {
  return kr210::config::load_scene(kr210::config::default_scene_path());
}

struct Run {
  double max_error = 0.0;
};

TEST(SimWorldSim, HoldsHomeAgainstGravity) {
  kr210::sim::SimBackend sim(test_robot(), scene(), {});
  ASSERT_TRUE(sim.configure().ok);
  ASSERT_TRUE(sim.activate().ok);
  const JointVector home = sim.state().position_rad;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 2000; ++i) {
    ASSERT_EQ(sim.read(i * 1ms, 1ms), kr210::hal::ReturnType::ok);
    ASSERT_EQ(sim.write(i * 1ms, 1ms), kr210::hal::ReturnType::ok);
  }
  std::printf(
      "us/cycle %.2f\n",
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
          2000);
  ASSERT_EQ(sim.read(2s, 1ms), kr210::hal::ReturnType::ok);
  const JointVector sag = sim.state().position_rad - home;
  std::printf("sag %s\n", (std::ostringstream() << sag.transpose()).str().c_str());
  std::printf("torque %s\n",
              (std::ostringstream() << sim.stats().max_abs_torque_nm.transpose()).str().c_str());
  EXPECT_LT(sag.cwiseAbs().maxCoeff(), 1e-3);
}

// Follows a full-speed PTP; returns the largest |measured - commanded| over the move and after.
double follow_ptp(kr210::sim::SimBackend& sim, const JointVector& target, double speed) {
  kr210::control::JointState start;
  start.q = sim.state().position_rad;
  kr210::control::Trajectory trajectory;
  const auto robot = test_robot();
  EXPECT_EQ(kr210::control::plan_ptp(robot.model.limits, start, target, speed, trajectory),
            kr210::control::PlanStatus::ok);
  double max_error = 0.0;
  const int cycles = static_cast<int>(trajectory.duration_s() * 1000) + 500;
  kr210::control::JointState sample;
  for (int i = 0; i < cycles; ++i) {
    EXPECT_EQ(sim.read(i * 1ms, 1ms), kr210::hal::ReturnType::ok);
    // The loop's bound compares the measurement with the command it last sent.
    max_error = std::max(
        max_error, (sim.state().position_rad - sim.command().position_rad).cwiseAbs().maxCoeff());
    trajectory.sample(i * 1e-3, sample);
    sim.command().position_rad = sample.q;
    sim.command().velocity_ff_rad_s = sample.qd;
    EXPECT_EQ(sim.write(i * 1ms, 1ms), kr210::hal::ReturnType::ok);
  }
  return max_error;
}

TEST(SimWorldSim, FollowsFullSpeedJointMovesClosely) {
  kr210::sim::SimBackend sim(test_robot(), scene(), {});
  ASSERT_TRUE(sim.configure().ok);
  ASSERT_TRUE(sim.activate().ok);
  JointVector far;
  far << 1.6, 0.9, -1.2, 2.5, 1.5, 3.0;
  const auto t0 = std::chrono::steady_clock::now();
  const double e1 = follow_ptp(sim, far, 1.0);
  const double e2 = follow_ptp(sim, JointVector::Zero(), 1.0);
  std::printf(
      "us/cycle %.2f\n",
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
          sim.stats().steps);
  std::printf("err %g %g torque %s sat %ld\n", e1, e2,
              (std::ostringstream() << sim.stats().max_abs_torque_nm.transpose()).str().c_str(),
              (long)sim.stats().saturated_steps);
  EXPECT_LT(e1, 0.01);
  EXPECT_LT(e2, 0.01);
  EXPECT_LT((sim.state().position_rad).cwiseAbs().maxCoeff(), 1e-3);
}

}  // namespace
