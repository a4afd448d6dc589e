// Holding on the brakes (hold_with_brake) in the stepped controller against the loopback machine
// with brakes (LoopbackHardware::enable_hold): the standstill time, engage then disable, a motion
// that waits for the release and starts from the held position without a jump, a stop or a fault
// while it waits, and the refusal on a backend that cannot hold.
#include "alloc_guard.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

// A namespace of its own: the unity build puts this file beside controller_test.cpp.
namespace kr210::control::brake_hold_test {
namespace {

constexpr double kRateHz = 1000.0;
constexpr double kHoldAfterS = 0.2;
constexpr int kEngageCycles = 20;
constexpr int kReleaseCycles = 30;

JointVector start_q() {
  JointVector q;
  q << 0.0, 0.2, -0.2, 0.0, 0.5, 0.0;
  return q;
}

JointVector goal_q() {
  JointVector q;
  q << 0.3, 0.1, -0.1, 0.2, 0.4, 0.3;
  return q;
}

Trajectory ptp(const JointVector& from, const JointVector& to) {
  JointState s;
  s.q = from;
  Trajectory t;
  EXPECT_EQ(plan_ptp(kinematics::kr210_defaults().limits, s, to, 1.0, t), PlanStatus::ok);
  return t;
}

config::RobotConfig kr210() {
  config::RobotConfig r;
  r.model = kinematics::kr210_defaults();
  return r;
}

config::ControllerConfig loop_config(double hold_after_s = 0.0) {
  config::ControllerConfig c;
  c.backend = "loopback";
  c.rate_hz = kRateHz;
  c.telemetry.enabled = false;
  c.hold_after_s = hold_after_s;
  return c;
}

struct HoldRig {
  HoldRig() {
    hw.enable_hold(kEngageCycles, kReleaseCycles, kHoldAfterS);
    controller.configure();
    controller.activate();
  }
  /// One cycle, recording the status and the events.
  ControllerStatus step() {
    EXPECT_TRUE(controller.step());
    Event e;
    while (controller.poll_event(e)) {
      events.push_back(e);
    }
    const ControllerStatus s = controller.status();
    trace.push_back(s);
    return s;
  }
  template <typename Done>
  std::uint64_t step_until(Done&& done, std::uint64_t max_cycles) {
    std::uint64_t n = 0;
    while (n < max_cycles && !done(step())) {
      ++n;
    }
    return n;
  }
  [[nodiscard]] int count(EventKind kind) const {
    int n = 0;
    for (const Event& e : events) {
      n += e.kind == kind ? 1 : 0;
    }
    return n;
  }
  config::RobotConfig robot = kr210();
  config::ControllerConfig config = loop_config();
  hal::LoopbackHardware hw{start_q()};
  Controller controller{robot, config, hw};
  std::vector<Event> events;
  std::vector<ControllerStatus> trace;
};

TEST(ControllerBrakeHold, EngagesAfterStandstillAndReleasesForTheNextMotionWithoutAJump) {
  HoldRig rig;
  const SubmitResult first = rig.controller.submit(ptp(start_q(), goal_q()));
  ASSERT_TRUE(first.ok()) << first.error;
  rig.step_until([&](const ControllerStatus& s) { return s.last_finished_id == first.id; }, 20000);
  const double done_t = rig.trace.back().t_s;
  ASSERT_EQ(rig.trace.back().hold, hal::HoldState::released);

  // Standing still: nothing before hold_after_s, then engaging, then held with drives disabled.
  rig.step_until([](const ControllerStatus& s) { return s.hold != hal::HoldState::released; },
                 2000);
  const double engage_t = rig.trace.back().t_s;
  EXPECT_EQ(rig.trace.back().hold, hal::HoldState::engaging);
  EXPECT_GE(engage_t - done_t, kHoldAfterS - 1e-9);
  EXPECT_LE(engage_t - done_t, kHoldAfterS + 3.0 / kRateHz);
  rig.step_until([](const ControllerStatus& s) { return s.hold == hal::HoldState::held; }, 1000);
  EXPECT_EQ(rig.trace.back().hold, hal::HoldState::held);
  EXPECT_NEAR(rig.trace.back().t_s - engage_t, kEngageCycles / kRateHz, 2.0 / kRateHz);
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(rig.hw.state().drive[static_cast<std::size_t>(j)], hal::DriveStatus::disabled);
  }
  for (int i = 0; i < 100; ++i) {
    (void)rig.step();  // stays held: no motion is waiting
  }
  EXPECT_EQ(rig.trace.back().hold, hal::HoldState::held);
  EXPECT_EQ(rig.hw.holds(), 1u);

  // The next motion is planned from the held command; it waits for enable + release.
  const JointVector held = rig.trace.back().q;
  EXPECT_LT((rig.trace.back().q_cmd - held).cwiseAbs().maxCoeff(), 1e-12);
  const SubmitResult second = rig.controller.submit(ptp(rig.controller.status().q_cmd, start_q()));
  ASSERT_TRUE(second.ok());
  const std::size_t submitted_at = rig.trace.size();
  rig.step_until([&](const ControllerStatus& s) { return s.last_finished_id == second.id; }, 20000);
  EXPECT_EQ(rig.count(EventKind::motion_rejected), 0);
  EXPECT_EQ(rig.hw.releases(), 1u);
  EXPECT_LT((rig.trace.back().q_cmd - start_q()).cwiseAbs().maxCoeff(), 1e-9);

  // Nothing moved before the release was complete, and the command never stepped: consecutive
  // commands differ by at most what the joint velocity limits allow in one period.
  const auto& limits = kinematics::kr210_defaults().limits;
  std::size_t released_at = 0;
  for (std::size_t i = submitted_at; i < rig.trace.size(); ++i) {
    if (released_at == 0 && rig.trace[i].hold == hal::HoldState::released) {
      released_at = i;
    }
    if (released_at == 0) {
      EXPECT_LT((rig.trace[i].q_cmd - held).cwiseAbs().maxCoeff(), 1e-12) << i;
    }
    for (int j = 0; j < 6; ++j) {
      const double step = std::abs(rig.trace[i].q_cmd[j] - rig.trace[i - 1].q_cmd[j]);
      ASSERT_LE(step, limits.velocity_rad_s[j] / kRateHz + 1e-9) << "cycle " << i << " joint " << j;
    }
  }
  ASSERT_GT(released_at, submitted_at);
  EXPECT_GE(released_at - submitted_at, static_cast<std::size_t>(kReleaseCycles));
  // The first command after the release is the held position (a plan from it starts there).
  EXPECT_LT((rig.trace[released_at].q_cmd - held).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(rig.hw.moves_against_brake(), 0u);
  EXPECT_EQ(rig.count(EventKind::brakes_engaging), 1);
  EXPECT_EQ(rig.count(EventKind::brakes_held), 1);
  EXPECT_EQ(rig.count(EventKind::brakes_releasing), 1);
  EXPECT_EQ(rig.count(EventKind::brakes_released), 1);
  EXPECT_FALSE(rig.trace.back().fault.latched());
  rig.controller.shutdown();
}

TEST(ControllerBrakeHold, AMotionSubmittedWhileEngagingWaitsAndTheCyclesAllocateNothing) {
  HoldRig rig;
  rig.step_until([](const ControllerStatus& s) { return s.hold == hal::HoldState::engaging; },
                 1000);
  ASSERT_EQ(rig.trace.back().hold, hal::HoldState::engaging);
  const SubmitResult id = rig.controller.submit(ptp(rig.controller.status().q_cmd, goal_q()));
  ASSERT_TRUE(id.ok());
  std::uint64_t allocations = 0;
  {
    testing::AllocGuard guard;
    for (int i = 0; i < 5000 && rig.controller.status().last_finished_id != id.id; ++i) {
      (void)rig.controller.step();
    }
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0u);
  Event e;
  while (rig.controller.poll_event(e)) {
    rig.events.push_back(e);
  }
  EXPECT_EQ(rig.controller.status().last_finished_id, id.id);
  EXPECT_EQ(rig.count(EventKind::motion_rejected), 0);
  EXPECT_EQ(rig.count(EventKind::sequence_done), 1);
  EXPECT_EQ(rig.count(EventKind::brakes_released), 1);
  EXPECT_EQ(rig.hw.moves_against_brake(), 0u);
  EXPECT_LT((rig.controller.status().q_cmd - goal_q()).cwiseAbs().maxCoeff(), 1e-9);
  rig.controller.shutdown();
}

TEST(ControllerBrakeHold, AStopWhileAMotionWaitsDropsItAndASecondOneIsBusy) {
  HoldRig rig;
  rig.step_until([](const ControllerStatus& s) { return s.hold == hal::HoldState::held; }, 2000);
  ASSERT_EQ(rig.trace.back().hold, hal::HoldState::held);
  const JointVector q = rig.controller.status().q_cmd;
  ASSERT_TRUE(rig.controller.submit(ptp(q, goal_q())).ok());
  ASSERT_TRUE(rig.controller.submit(ptp(q, goal_q())).ok());
  (void)rig.step();
  EXPECT_EQ(rig.count(EventKind::motion_rejected), 1);  // the second: one motion waits at a time
  ASSERT_TRUE(rig.controller.request_stop());
  for (int i = 0; i < 200; ++i) {
    (void)rig.step();
  }
  EXPECT_EQ(rig.count(EventKind::motion_rejected), 2);
  EXPECT_EQ(rig.count(EventKind::motion_accepted), 0);
  EXPECT_LT((rig.controller.status().q - q).cwiseAbs().maxCoeff(), 1e-12);  // it never moved
  EXPECT_EQ(rig.hw.moves_against_brake(), 0u);
  rig.controller.shutdown();
}

/// A hook that nudges joint 1 while the controller lets it drive (as a jog would), for a while.
class NudgingHook final : public CycleHook {
 public:
  HookResult update(const CycleContext& ctx, const hal::JointState& /*measured*/,
                    JointState& setpoint) noexcept override {
    if (ctx.motion == MotionMode::idle && ctx.last_command != nullptr && nudges < 100) {
      setpoint.q[0] = ctx.last_command->q[0] + 1e-5;
      ++nudges;
    } else if (ctx.motion == MotionMode::holding) {
      ++held_cycles;
      setpoint.q[0] += 0.01;  // tries to move against the brakes: must be overridden
    }
    return {};
  }
  int nudges = 0;
  int held_cycles = 0;
};

TEST(ControllerBrakeHold, AHookMovingTheArmIsMotionAndCannotMoveItWhileHeld) {
  HoldRig rig;
  NudgingHook hook;
  rig.controller.set_cycle_hook(&hook);
  // 100 cycles of nudges keep it from standing still: the hold comes hold_after_s after them.
  rig.step_until([](const ControllerStatus& s) { return s.hold != hal::HoldState::released; },
                 2000);
  EXPECT_EQ(hook.nudges, 100);
  EXPECT_NEAR(rig.trace.back().t_s, (100 + kHoldAfterS * kRateHz) / kRateHz, 3.0 / kRateHz);
  const JointVector held = rig.trace.back().q_cmd;
  for (int i = 0; i < 300; ++i) {
    (void)rig.step();
  }
  EXPECT_EQ(rig.trace.back().hold, hal::HoldState::held);
  EXPECT_GT(hook.held_cycles, 250);
  EXPECT_EQ(rig.trace.back().q_cmd, held);
  EXPECT_EQ(rig.hw.moves_against_brake(), 0u);
  rig.controller.shutdown();
}

TEST(ControllerBrakeHold, ABackendThatCannotHoldIsRefusedClearly) {
  const config::RobotConfig robot = kr210();
  const config::ControllerConfig config = loop_config(1.5);
  hal::LoopbackHardware hw{start_q()};  // no enable_hold: no brakes
  Controller controller{robot, config, hw};
  try {
    controller.configure();
    FAIL() << "configure accepted holding on a backend without brakes";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("hold_with_brake"), std::string::npos) << what;
    EXPECT_NE(what.find("loopback backend cannot"), std::string::npos) << what;
  }
  // Without the request it configures, and never asks for a hold.
  const config::ControllerConfig plain_config = loop_config();
  hal::LoopbackHardware plain{start_q()};
  Controller ok{robot, plain_config, plain};
  ok.configure();
  ok.activate();
  for (int i = 0; i < 3000; ++i) {
    (void)ok.step();
  }
  EXPECT_EQ(ok.status().hold, hal::HoldState::released);
  EXPECT_EQ(plain.holds(), 0u);
  ok.shutdown();
}

}  // namespace
}  // namespace kr210::control::brake_hold_test
