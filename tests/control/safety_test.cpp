// The safety supervisor's checks, one violation at a time.
#include "kr210/control/safety.hpp"
#include "alloc_guard.hpp"
#include "kr210/kinematics/model.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>

namespace kr210::control {
namespace {

using namespace std::chrono_literals;

constexpr double kPeriod = 0.001;

struct Fixture {
  kinematics::JointLimits limits = kinematics::kr210_defaults().limits;
  config::SafetyConfig config{};
  SafetySupervisor supervisor{limits, config, kPeriod};
  JointState previous{};
};

hal::JointState fresh_state(const JointVector& q, hal::Duration stamp) {
  hal::JointState s;
  s.position_rad = q;
  s.stamp = stamp;
  s.drive.fill(hal::DriveStatus::enabled);
  return s;
}

TEST(SafetySupervisor, AGoodStateAndCommandPass) {
  Fixture f;
  EXPECT_TRUE(f.supervisor.check_state(fresh_state(f.previous.q, 10ms), f.previous.q, 10ms).ok());
  f.previous.qd[0] = 0.1;
  f.previous.qdd[0] = 1.0;
  JointState command = f.previous;
  command.q[0] += 0.1 * kPeriod;
  command.qd[0] += 1.0 * kPeriod;
  EXPECT_TRUE(f.supervisor.check_command(command, f.previous, kPeriod).ok());
}

TEST(SafetySupervisor, NonFiniteCommandIsCaughtOnTheRightJoint) {
  Fixture f;
  JointState command = f.previous;
  command.q[3] = std::numeric_limits<double>::quiet_NaN();
  const Violation v = f.supervisor.check_command(command, f.previous, kPeriod);
  EXPECT_EQ(v.reason, FaultReason::command_not_finite);
  EXPECT_EQ(v.joint, 3);
  command = f.previous;
  command.qd[1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(f.supervisor.check_command(command, f.previous, kPeriod).reason,
            FaultReason::command_not_finite);
}

TEST(SafetySupervisor, PositionVelocityAccelerationLimits) {
  Fixture f;
  JointState command = f.previous;
  command.q[2] = f.limits.upper_rad[2] + 1e-3;
  f.previous.q[2] = command.q[2];
  Violation v = f.supervisor.check_command(command, f.previous, kPeriod);
  EXPECT_EQ(v.reason, FaultReason::command_position_limit);
  EXPECT_EQ(v.joint, 2);
  EXPECT_DOUBLE_EQ(v.limit, f.limits.upper_rad[2]);

  Fixture g;
  command = g.previous;
  command.qd[4] = 1.1 * g.limits.velocity_rad_s[4];  // above the 1.05 factor
  command.q[4] = command.qd[4] * kPeriod;
  EXPECT_EQ(g.supervisor.check_command(command, g.previous, kPeriod).reason,
            FaultReason::command_velocity_limit);

  // A position jump with no set-point velocity is caught by the finite difference.
  command = g.previous;
  command.q[0] = 0.01;  // 10 rad/s over 1 ms
  v = g.supervisor.check_command(command, g.previous, kPeriod);
  EXPECT_EQ(v.reason, FaultReason::command_velocity_limit);
  EXPECT_NEAR(v.value, 10.0, 1e-9);

  command = g.previous;
  command.qdd[1] = 2.0 * g.limits.acceleration_rad_s2[1];
  EXPECT_EQ(g.supervisor.check_command(command, g.previous, kPeriod).reason,
            FaultReason::command_acceleration_limit);
}

TEST(SafetySupervisor, CommandThatCannotStopInsideTheLimitsIsRefused) {
  Fixture f;
  JointState command = f.previous;
  command.q[0] = f.limits.upper_rad[0] - 0.01;  // 10 mrad before the limit
  command.qd[0] = 1.0;                          // needs ~90 mrad to stop
  f.previous = command;
  f.previous.q[0] -= 1.0 * kPeriod;
  const Violation v = f.supervisor.check_command(command, f.previous, kPeriod);
  EXPECT_EQ(v.reason, FaultReason::command_stop_distance);
  EXPECT_EQ(v.joint, 0);
  EXPECT_GT(v.value, f.limits.upper_rad[0]);
}

TEST(SafetySupervisor, StateChecks) {
  Fixture f;
  const JointVector q = JointVector::Constant(0.1);
  hal::JointState s = fresh_state(q, 100ms);
  s.position_rad[5] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f.supervisor.check_state(s, q, 100ms).reason, FaultReason::state_not_finite);

  s = fresh_state(q, 100ms - 10ms);  // exactly the timeout (10 cycles): still fresh
  EXPECT_TRUE(f.supervisor.check_state(s, q, 100ms).ok());
  s = fresh_state(q, 100ms - 11ms);
  const Violation stale = f.supervisor.check_state(s, q, 100ms);
  EXPECT_EQ(stale.reason, FaultReason::feedback_stale);
  EXPECT_NEAR(stale.value, 0.011, 1e-12);

  s = fresh_state(q, 100ms);
  s.position_rad[1] += 0.06;
  const Violation follow = f.supervisor.check_state(s, q, 100ms);
  EXPECT_EQ(follow.reason, FaultReason::following_error);
  EXPECT_EQ(follow.joint, 1);

  s = fresh_state(q, 100ms);
  s.drive[2] = hal::DriveStatus::fault;
  EXPECT_EQ(f.supervisor.check_state(s, q, 100ms).reason, FaultReason::drive_fault);
  EXPECT_TRUE(is_backend_fault(FaultReason::drive_fault));
  EXPECT_FALSE(is_backend_fault(FaultReason::following_error));

  JointVector beyond = q;
  beyond[0] = f.limits.lower_rad[0] - 0.01;
  EXPECT_EQ(f.supervisor.check_state(fresh_state(beyond, 100ms), beyond, 100ms).reason,
            FaultReason::state_position_limit);
}

TEST(SafetySupervisor, ChecksAllocateNothing) {
  Fixture f;
  f.previous.qd.setConstant(0.5);
  JointState command = f.previous;
  command.q = command.qd * kPeriod;
  const hal::JointState s = fresh_state(f.previous.q, 1ms);
  testing::AllocGuard guard;
  int bad = 0;
  for (int i = 0; i < 10000; ++i) {
    bad += f.supervisor.check_command(command, f.previous, kPeriod).ok() ? 0 : 1;
    bad += f.supervisor.check_state(s, f.previous.q, 1ms).ok() ? 0 : 1;
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(bad, 0);
  EXPECT_STREQ(to_string(FaultReason::feedback_stale), "feedback_stale");
}

}  // namespace
}  // namespace kr210::control
