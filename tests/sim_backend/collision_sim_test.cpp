// Collisions in the ODE world: a joint move planned with no collision check drives link_4 into
// shelf board 2; the simulator reports it through the HAL, the controller latches `collision`
// naming the link and the board and makes a controlled stop. And the reverse: moves clear of
// the scene report nothing.
#include "kr210/control/controller.hpp"
#include "kr210/motion/trajectory.hpp"
#include "kr210/sim_backend/sim.hpp"

#include "kr210/config/controller.hpp"
#include "kr210/config/scene.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <numbers>
#include <string>
#include <vector>

namespace {

using kr210::testing::shipped::controller_config;
using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

using kr210::control::Controller;
using kr210::control::Event;
using kr210::control::EventKind;
using kr210::control::FaultReason;
using kr210::hal::JointVector;

constexpr double kDeg = std::numbers::pi / 180.0;

struct MoveRun {
  std::vector<Event> events;
  kr210::control::ControllerStatus end;
  double max_speed_after_stop = 0.0;  // |qd_cmd| once the stop has ended
  double fault_t_s = -1.0;
  double stopped_t_s = -1.0;
};

// One PTP from home to `goal` at `speed`, planned with no collision check, run until the
// motion has ended (or stopped) and a second has passed.
MoveRun run_ptp(kr210::sim::SimBackend& sim, const JointVector& goal, double speed) {
  const auto config = controller_config();
  Controller controller(robot(), config, sim);
  controller.configure();
  controller.activate();
  kr210::motion::JointState start;
  start.q = controller.status().q_cmd;
  kr210::motion::Trajectory trajectory;
  EXPECT_EQ(kr210::motion::plan_ptp(robot().model.limits, start, goal, speed, trajectory),
            kr210::motion::PlanStatus::ok);
  EXPECT_TRUE(controller.submit(trajectory).ok());
  MoveRun run;
  const auto cycles =
      static_cast<std::uint64_t>((trajectory.duration_s() + 2.0) / controller.period_s());
  for (std::uint64_t i = 0; i < cycles && controller.step(); ++i) {
    Event e;
    while (controller.poll_event(e)) {
      if (e.kind == EventKind::fault_latched && run.fault_t_s < 0.0) {
        run.fault_t_s = e.t_s;
      }
      if (e.kind == EventKind::stopped && run.stopped_t_s < 0.0) {
        run.stopped_t_s = e.t_s;
      }
      run.events.push_back(e);
    }
    if (run.stopped_t_s >= 0.0) {
      run.max_speed_after_stop =
          std::max(run.max_speed_after_stop, controller.status().qd_cmd.cwiseAbs().maxCoeff());
    }
  }
  run.end = controller.status();
  controller.shutdown();
  return run;
}

TEST(CollisionSim, LinkDrivenIntoABoardLatchesCollisionAndStops) {
  kr210::sim::SimBackend sim(robot(), scene(), {});
  // Leaning far forward with the wrist folded up: link_4 (the forearm's wrist end) comes down
  // on board 2 first (the collision checker finds the same pair 1.66 s into this move).
  const JointVector goal = (JointVector() << 0, 70, -50, 0, -90, 0).finished() * kDeg;
  const MoveRun run = run_ptp(sim, goal, 0.3);

  const auto& fault = run.end.fault;
  ASSERT_EQ(fault.reason, FaultReason::collision) << fault.message.data();
  EXPECT_STREQ(fault.part.data(), "link_4");
  EXPECT_STREQ(fault.obstacle.data(), "shelf.board_2");
  EXPECT_NE(std::string(fault.message.data()).find("link_4 hit shelf.board_2"), std::string::npos)
      << fault.message.data();
  EXPECT_GT(fault.value, 0.0);   // the depth when detected [m]
  EXPECT_LT(fault.value, 0.01);  // found at first contact, not deep inside
  EXPECT_NEAR(run.fault_t_s, 1.66, 0.1);

  // The simulator saw it as the HAL reports it.
  EXPECT_GE(sim.stats().collision_events, 1);
  EXPECT_STREQ(sim.collision().part.data(), "link_4");
  EXPECT_STREQ(sim.collision().other.data(), "shelf.board_2");

  // A controlled stop: the stop event follows the fault within a jerk-limited braking time, the
  // command is at rest afterwards and the arm stopped well short of the goal.
  ASSERT_GE(run.stopped_t_s, 0.0) << "no stop";
  EXPECT_GT(run.stopped_t_s, run.fault_t_s);
  EXPECT_LT(run.stopped_t_s - run.fault_t_s, 1.0);
  EXPECT_EQ(run.max_speed_after_stop, 0.0);
  EXPECT_TRUE(run.end.at_rest());
  EXPECT_GT((run.end.q - goal).cwiseAbs().maxCoeff(), 0.2);
  // The first fault counts: nothing else was latched, and the collision came first.
  int faults = 0;
  for (const Event& e : run.events) {
    faults += e.kind == EventKind::fault_latched ? 1 : 0;
  }
  EXPECT_EQ(faults, 1);
  EXPECT_LT(run.end.fault.t_s, run.stopped_t_s);
}

TEST(CollisionSim, MovesClearOfTheSceneReportNothing) {
  kr210::sim::SimBackend sim(robot(), scene(), {});
  // Swung round to the left and raised: nothing of the arm meets the shelf, the bin or itself.
  const JointVector goal = (JointVector() << 60, -20, -30, 90, 45, 0).finished() * kDeg;
  const MoveRun run = run_ptp(sim, goal, 1.0);
  EXPECT_FALSE(run.end.fault.latched()) << run.end.fault.message.data();
  EXPECT_EQ(sim.stats().collision_events, 0);
  EXPECT_FALSE(sim.collision().active);
  EXPECT_LT((run.end.q - goal).cwiseAbs().maxCoeff(), 1e-3);
}

}  // namespace
