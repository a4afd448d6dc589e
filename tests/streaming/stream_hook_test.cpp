// The loop side of the real-time plane on the stepped controller and the loopback machine:
// joint and Cartesian streams, the timeout fault and its controlled stop, release and restart,
// refusals, and no allocation on the cycle.
#include "kr210/streaming/stream_hook.hpp"
#include "alloc_guard.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "streaming_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

namespace kr210::streaming {
namespace {

using test::home;
using test::kr210;

using control::ControllerStatus;
using control::Event;
using control::EventKind;
using control::FaultReason;
using control::MotionMode;
using control::SafetyState;

config::ControllerConfig stepped() {
  config::ControllerConfig c;
  c.backend = "loopback";
  c.rate_hz = 1000.0;
  c.telemetry.enabled = false;  // the Controller copies its config: set before it is built
  return c;
}

struct Rig {
  explicit Rig(StreamConfig stream = {}) : hook(robot.model, stream) {
    controller.set_cycle_hook(&hook);
    controller.configure();
    controller.activate();
  }
  // One loop cycle; a target is offered first when given (sender time = loop time).
  void cycle(const Target* target = nullptr) {
    if (target != nullptr) {
      TargetSample s;
      s.target = *target;
      s.target.sequence = ++sequence;
      s.target.sender_time_ns =
          static_cast<std::uint64_t>(controller.status().cycle) * 1000000u + 1;
      s.received_ns = control::monotonic_now_ns();  // as the receiver stamps it
      ASSERT_TRUE(hook.offer(s));
    }
    ASSERT_TRUE(controller.step());
  }
  std::vector<Event> events() {
    std::vector<Event> out;
    Event e;
    while (controller.poll_event(e)) {
      out.push_back(e);
    }
    return out;
  }
  config::RobotConfig robot = kr210();
  config::ControllerConfig config = stepped();
  StreamHook hook;
  hal::LoopbackHardware hw{home()};
  control::Controller controller{robot, config, hw};
  std::uint32_t sequence = 0;
};

Target joint_target(const JointVector& q) {
  Target t;
  t.type = TargetType::joint;
  for (int j = 0; j < 6; ++j) {
    t.value[static_cast<std::size_t>(j)] = q[j];
  }
  return t;
}

Target pose_target(const kinematics::Pose& pose) {
  Target t;
  t.type = TargetType::cartesian;
  const Eigen::Vector3d rpy = kinematics::rpy_from_rotation(pose.linear());
  t.value = {pose.translation().x(),
             pose.translation().y(),
             pose.translation().z(),
             rpy.x(),
             rpy.y(),
             rpy.z()};
  return t;
}

JointVector wave(double t_s) {
  JointVector q = home();
  for (int j = 0; j < 6; ++j) {
    q[j] += 0.2 * std::sin(2.0 * t_s + j);
  }
  return q;
}

bool has_fault_event(const std::vector<Event>& events, FaultReason reason) {
  for (const Event& e : events) {
    if (e.kind == EventKind::fault_latched && e.fault == reason) {
      return true;
    }
  }
  return false;
}

TEST(StreamHook, FaultReasonIsNamed) {
  EXPECT_STREQ(control::to_string(FaultReason::stream_timeout), "stream_timeout");
  EXPECT_STREQ(control::to_string(MotionMode::streaming), "streaming");
}

TEST(StreamHook, ConfigRefusedWithTheFieldName) {
  StreamConfig c;
  c.timeout_cycles = 0;
  try {
    validate(c);
    FAIL() << "timeout_cycles = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("timeout_cycles"), std::string::npos) << e.what();
  }
  c = {};
  c.ring_capacity = 48;
  EXPECT_THROW(validate(c), std::invalid_argument);
  c = {};
  c.speed_fraction = 1.5;
  EXPECT_THROW(validate(c), std::invalid_argument);
}

TEST(StreamHook, JointStreamAt250HzIsFollowedAndOwnsTheArm) {
  Rig rig;
  double worst = 0.0;
  for (int i = 0; i < 4000; ++i) {
    const double t = i * 1e-3;
    const Target target = joint_target(wave(t));
    rig.cycle(i % 4 == 0 ? &target : nullptr);
    const ControllerStatus s = rig.controller.status();
    ASSERT_EQ(s.safety, SafetyState::ok) << s.fault.message.data();
    if (i > 1500) {
      worst = std::max(worst, (s.q_cmd - wave(t + 1e-3)).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 2e-3);  // the reference is extrapolated linearly between 4 ms targets
  const ControllerStatus s = rig.controller.status();
  EXPECT_EQ(s.motion, MotionMode::streaming);
  EXPECT_FALSE(s.at_rest());
  const LoopSideState loop = rig.hook.snapshot();
  EXPECT_EQ(loop.mode, PlaneMode::streaming);
  EXPECT_EQ(loop.taken, 1000u);
  EXPECT_EQ(loop.last_sequence, rig.sequence);
  EXPECT_EQ(loop.streams, 1u);
  // A submitted motion is refused while the stream drives the arm.
  control::Trajectory rest;
  rest.set_rest(s.q_cmd);
  ASSERT_TRUE(rig.controller.submit(rest).ok());
  (void)rig.events();
  rig.cycle();
  bool rejected = false;
  for (const Event& e : rig.events()) {
    rejected = rejected || (e.kind == EventKind::motion_rejected &&
                            std::strstr(e.message.data(), "real-time stream") != nullptr);
  }
  EXPECT_TRUE(rejected);
}

TEST(StreamHook, CartesianCircleTrackedNearestWithoutFlips) {
  Rig rig;
  const kinematics::Pose centre = kinematics::forward(rig.robot.model, home());
  const double radius = 0.1, omega = 2.0 * M_PI / 4.0;
  auto on_circle = [&](double t) {
    kinematics::Pose p = centre;
    p.translation() +=
        Eigen::Vector3d(0.0, radius * std::sin(omega * t), radius * (std::cos(omega * t) - 1.0));
    return p;
  };
  double worst_contour = 0.0, worst_aligned = 0.0;
  JointVector previous = rig.controller.status().q_cmd;
  double worst_step = 0.0;
  for (int i = 0; i < 9000; ++i) {
    const double t = i * 1e-3;
    const Target target = pose_target(on_circle(t));
    rig.cycle(i % 4 == 0 ? &target : nullptr);
    const ControllerStatus s = rig.controller.status();
    ASSERT_EQ(s.safety, SafetyState::ok) << s.fault.message.data();
    worst_step = std::max(worst_step, (s.q_cmd - previous).cwiseAbs().maxCoeff());
    previous = s.q_cmd;
    if (i > 1000) {
      const Eigen::Vector3d tcp = kinematics::forward(rig.robot.model, s.q_cmd).translation();
      const Eigen::Vector3d c = centre.translation() + Eigen::Vector3d(0, 0, -radius);
      const Eigen::Vector3d d = tcp - c;
      const double contour = std::hypot(d.x(), std::hypot(d.y(), d.z()) - radius);
      worst_contour = std::max(worst_contour, contour);
      worst_aligned = std::max(worst_aligned, (tcp - on_circle(t + 1e-3).translation()).norm());
    }
  }
  EXPECT_LT(worst_contour, 0.5e-3);
  EXPECT_LT(worst_aligned, 1e-3);
  EXPECT_LT(worst_step, 0.01) << "a joint jumped: branch flip";
  EXPECT_EQ(rig.hook.snapshot().rejected, 0u);
}

TEST(StreamHook, StreamStopLatchesStreamTimeoutWithControlledStopInTheConfiguredCycles) {
  StreamConfig config;
  config.timeout_cycles = 15;
  Rig rig(config);
  int last_target_cycle = 0;
  for (int i = 0; i < 2000; ++i) {
    const Target target = joint_target(wave(i * 1e-3));
    if (i % 4 == 0) {
      last_target_cycle = i;
    }
    rig.cycle(i % 4 == 0 ? &target : nullptr);
  }
  ASSERT_GT(rig.controller.status().qd_cmd.cwiseAbs().maxCoeff(), 0.1) << "moving when it stops";
  (void)rig.events();
  int fault_cycle = -1;
  for (int i = 2000; i < 6000; ++i) {
    rig.cycle();
    const ControllerStatus s = rig.controller.status();
    if (fault_cycle < 0 && s.fault.latched()) {
      fault_cycle = i;
      EXPECT_EQ(s.fault.reason, FaultReason::stream_timeout);
      EXPECT_EQ(s.fault.value, 15.0);
      EXPECT_EQ(s.fault.limit, 15.0);
      EXPECT_NE(std::strstr(s.fault.message.data(), "stream_timeout"), nullptr)
          << s.fault.message.data();
      EXPECT_EQ(s.motion, MotionMode::stopping);
    }
    if (fault_cycle >= 0 && s.motion == MotionMode::idle) {
      break;
    }
  }
  // The stop starts in the 15th cycle without a target, counted from the last one taken.
  EXPECT_EQ(fault_cycle, last_target_cycle + 15);
  const ControllerStatus s = rig.controller.status();
  EXPECT_EQ(s.motion, MotionMode::idle);
  EXPECT_EQ(s.safety, SafetyState::fault);
  EXPECT_EQ(s.qd_cmd.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_TRUE(has_fault_event(rig.events(), FaultReason::stream_timeout));
  EXPECT_EQ(rig.hook.snapshot().timeouts, 1u);
  EXPECT_EQ(rig.hook.snapshot().mode, PlaneMode::fault);

  // Acknowledge, and a new stream starts from where the arm rests.
  ASSERT_TRUE(rig.controller.acknowledge_fault());
  rig.cycle();
  EXPECT_EQ(rig.controller.status().safety, SafetyState::ok);
  const JointVector rest = rig.controller.status().q_cmd;
  const Target target = joint_target(rest + JointVector::Constant(0.05));
  for (int i = 0; i < 3000; ++i) {
    rig.cycle(i % 4 == 0 ? &target : nullptr);
  }
  EXPECT_LT((rig.controller.status().q_cmd - (rest + JointVector::Constant(0.05))).norm(), 1e-9);
  EXPECT_EQ(rig.hook.snapshot().streams, 2u);
}

TEST(StreamHook, RequestStopReleasesAndAStreamThatGoesOnCannotRestart) {
  StreamConfig config;
  config.timeout_cycles = 10;
  Rig rig(config);
  for (int i = 0; i < 1000; ++i) {
    const Target target = joint_target(wave(i * 1e-3));
    rig.cycle(i % 4 == 0 ? &target : nullptr);
  }
  ASSERT_TRUE(rig.controller.request_stop());
  // The peer keeps streaming: the arm stops and stays stopped.
  for (int i = 1000; i < 3000; ++i) {
    const Target target = joint_target(wave(i * 1e-3));
    rig.cycle(i % 4 == 0 ? &target : nullptr);
  }
  ControllerStatus s = rig.controller.status();
  EXPECT_EQ(s.motion, MotionMode::idle);
  EXPECT_EQ(s.safety, SafetyState::ok) << s.fault.message.data();
  EXPECT_EQ(s.qd_cmd.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(rig.hook.snapshot().mode, PlaneMode::released);
  // A pause of timeout_cycles, then the stream may start again.
  for (int i = 0; i < 10; ++i) {
    rig.cycle();
  }
  const Target target = joint_target(s.q_cmd);
  rig.cycle(&target);
  EXPECT_EQ(rig.controller.status().motion, MotionMode::streaming);
  EXPECT_EQ(rig.hook.snapshot().streams, 2u);
}

TEST(StreamHook, FinalTargetEndsTheStreamAtRestWithoutFault) {
  Rig rig;
  Target target = joint_target(home() + JointVector::Constant(0.1));
  target.final_target = true;
  rig.cycle(&target);
  for (int i = 0; i < 3000; ++i) {
    rig.cycle();
  }
  const ControllerStatus s = rig.controller.status();
  EXPECT_EQ(s.safety, SafetyState::ok);
  EXPECT_EQ(s.motion, MotionMode::idle);
  EXPECT_LT((s.q_cmd - (home() + JointVector::Constant(0.1))).norm(), 1e-12);
  EXPECT_EQ(rig.hook.snapshot().timeouts, 0u);
}

TEST(StreamHook, JumpsAndOutOfLimitTargetsAreRefusedAndCounted) {
  Rig rig;
  const Target near = joint_target(home() + JointVector::Constant(0.01));
  rig.cycle(&near);
  JointVector far = home();
  far[3] += 1.0;  // > max_target_jump_rad from the previous target
  const Target jump = joint_target(far);
  rig.cycle(&jump);
  JointVector beyond = home();
  beyond[1] = 3.0;  // joint 2 limit is 85 deg
  const Target out = joint_target(beyond);
  rig.cycle(&out);
  Target unreachable = pose_target(kinematics::forward(rig.robot.model, home()));
  unreachable.value[0] = 10.0;
  rig.cycle(&unreachable);
  for (int i = 0; i < 10; ++i) {
    rig.cycle(&near);
  }
  const LoopSideState loop = rig.hook.snapshot();
  EXPECT_EQ(loop.rejected, 3u);
  EXPECT_EQ(loop.taken, 11u);
  EXPECT_LT((loop.q_ref - (home() + JointVector::Constant(0.01))).norm(), 1e-12);
}

TEST(StreamHook, AStreamStartsOnlyFromAFreshTargetReachableFromTheCommand) {
  Rig rig;
  rig.cycle();
  // Received longer ago than timeout_cycles periods: stale, dropped.
  TargetSample old;
  old.target = joint_target(home() + JointVector::Constant(0.01));
  old.target.sequence = ++rig.sequence;
  old.received_ns = control::monotonic_now_ns() - 1'000'000'000;
  ASSERT_TRUE(rig.hook.offer(old));
  rig.cycle();
  // Fresh, but further than max_target_jump_rad from where the arm is: starts nothing.
  JointVector far = home();
  far[0] += 1.0;
  const Target jump = joint_target(far);
  rig.cycle(&jump);
  for (int i = 0; i < 5; ++i) {
    rig.cycle();
  }
  LoopSideState loop = rig.hook.snapshot();
  EXPECT_EQ(loop.stale, 1u);
  EXPECT_EQ(loop.rejected, 1u);
  EXPECT_EQ(loop.streams, 0u);
  EXPECT_EQ(rig.controller.status().motion, MotionMode::idle);
  EXPECT_EQ((rig.controller.status().q_cmd - home()).cwiseAbs().maxCoeff(), 0.0);
  // A fresh reachable one does.
  const Target near = joint_target(home() + JointVector::Constant(0.01));
  rig.cycle(&near);
  loop = rig.hook.snapshot();
  EXPECT_EQ(loop.streams, 1u);
  EXPECT_EQ(loop.taken, 1u);
}

TEST(StreamHook, StreamingCycleAllocatesNothing) {
  Rig rig;
  const kinematics::Pose centre = kinematics::forward(rig.robot.model, home());
  for (int i = 0; i < 100; ++i) {
    const Target t = pose_target(centre);
    rig.cycle(&t);
  }
  std::vector<Target> targets;
  for (int i = 0; i < 400; ++i) {
    kinematics::Pose p = centre;
    p.translation().y() += 0.05 * std::sin(i * 0.01);
    targets.push_back(pose_target(p));
  }
  kr210::testing::AllocGuard guard;
  for (int i = 0; i < 400; ++i) {
    rig.cycle(&targets[static_cast<std::size_t>(i)]);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(rig.controller.status().motion, MotionMode::streaming);
}

}  // namespace
}  // namespace kr210::streaming
