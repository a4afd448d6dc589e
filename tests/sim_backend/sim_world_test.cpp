// The ODE backend on its own: joint-space commands, following error, gravity, the gripper.
#include "kr210/sim_backend/sim.hpp"

#include "kr210/config/scene.hpp"
#include "kr210/kinematics/model.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

namespace {

using kr210::hal::JointVector;
using namespace std::chrono_literals;

// Until config/kr210.yaml and load_robot land, the robot facts of shared/reference/kr210.md.
kr210::config::RobotConfig test_robot() {
  kr210::config::RobotConfig robot;
  robot.model = kr210::kinematics::kr210_defaults();
  const double masses[8] = {150, 138, 95, 71, 17, 7, 0.5, 0.3};
  const Eigen::Vector3d coms[8] = {{0, 0, 0},
                                   {0, 0, 0.4},
                                   {0, 0, 0.44751},
                                   {0.18842, 0.18344, -0.042799},
                                   {0.27146, -0.007326, 0},
                                   {0, 0, 0},
                                   {0, 0, 0},
                                   {0, 0, 0}};
  const Eigen::Vector3d inertias[8] = {
      {60, 70, 100},      {30, 50, 50},         {40, 40, 10},          {1, 10, 10},
      {0.18, 0.55, 0.64}, {0.04, 0.068, 0.068}, {0.004, 0.003, 0.003}, {1e-4, 2e-4, 1e-4}};
  for (int i = 0; i < 8; ++i) {
    robot.links[i] = {"link", masses[i], coms[i], inertias[i]};
  }
  const Eigen::Vector3d origins[7] = {{0, 0, 0.33},      {0.35, 0, 0.42}, {0, 0, 1.25},
                                      {0.96, 0, -0.054}, {0.54, 0, 0},    {0.193, 0, 0},
                                      {0.11, 0, 0}};
  const Eigen::Vector3d axes[7] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                   Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX(),
                                   Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX(),
                                   Eigen::Vector3d::UnitX()};
  for (int i = 0; i < 7; ++i) {
    robot.urdf_joints[i] = {"joint", origins[i], axes[i], i < 6 ? 300.0 : 0.0};
  }
  return robot;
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

}  // namespace
