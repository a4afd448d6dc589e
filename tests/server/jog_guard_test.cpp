// The jog's predictive scene check on its own (issue 26 item 2), cycle by cycle: "A2 +" from home
// leans the arm into the shelf; with the guard the jog stops short, at least the clearance from
// the scene, counting a stop that names the pair, and its cycles allocate nothing; without the
// guard the same jog goes on into the shelf (the negative control).
#include "alloc_guard.hpp"
#include "kr210/control/scene_check.hpp"
#include "kr210/server/jog.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <string>

// A namespace of its own: the unity build puts this file beside the other server tests.
namespace kr210::server::jog_guard_test {
namespace {

using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

constexpr double kPeriod = 1e-3;

/// Jogs joint `axis` at full jog speed for `seconds` from home (renewed every 0.1 s), then lets
/// it ramp down; the last setpoint.
control::JointState jog(JogHook& hook, int axis, double seconds, std::size_t* allocations) {
  control::JointState sp;
  sp.q = scene().task.home_joints_rad;
  hal::JointState measured;
  JogCommand c;
  c.kind = JogCommand::Kind::joint;
  c.axis = axis;
  c.fraction = 1.0;
  const int cycles = static_cast<int>(seconds / kPeriod);
  kr210::testing::AllocGuard guard;
  for (int k = 0; k < cycles + 2000; ++k) {
    if (k % 100 == 0 && k < cycles) {
      (void)hook.command(c);
    }
    hook.on_cycle_state(control::MotionMode::idle, control::SafetyState::ok);
    hook.on_cycle(k * kPeriod, measured, sp);
  }
  *allocations = guard.allocations();
  return sp;
}

TEST(JogGuard, AJogIntoTheShelfStopsShortOfItWithoutAllocating) {
  control::SceneCheck check(robot(), scene());
  const auto& g = robot().gripper;
  const control::Carry open =
      control::carry_at_opening(robot(), g.gap_at_zero_m - 2.0 * g.open_command_m);

  JogHook plain(robot().model, JogLimits{}, kPeriod);
  std::size_t allocations = 0;
  const control::JointState unguarded = jog(plain, 1, 3.0, &allocations);
  ASSERT_FALSE(check.clearance(unguarded.q, open).clear)
      << "the negative control: without the guard the jog must reach the shelf";

  JogHook hook(robot().model, JogLimits{}, kPeriod);
  SceneJogGuard guard(robot(), scene());
  hook.set_guard(&guard);
  const control::JointState end = jog(hook, 1, 3.0, &allocations);
  EXPECT_EQ(allocations, 0U);
  EXPECT_TRUE(end.qd.isZero(0.0)) << "not at rest";
  EXPECT_GT(end.q[1], 0.05) << "it did not jog at all";
  const control::Clearance c = check.clearance(end.q, open);
  std::printf("[measure] A2 jog stopped at %.3f rad: %s %.1f mm from %s\n", end.q[1],
              c.pair.part.c_str(), 1e3 * c.distance_m, c.pair.obstacle.c_str());
  EXPECT_GE(c.distance_m, scene().task.clearance_m);
  const JogStops stops = hook.stops();
  EXPECT_GE(stops.count, 1U);
  EXPECT_EQ(std::string(stops.obstacle).rfind("shelf.", 0), 0U) << stops.obstacle;
  EXPECT_FALSE(std::string(stops.part).empty());
}

}  // namespace
}  // namespace kr210::server::jog_guard_test
