// The loopback backend: an ideal machine, and its fault-injection hooks.
#include "kr210/hal/loopback.hpp"
#include "alloc_guard.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>

namespace kr210::hal {
namespace {

using namespace std::chrono_literals;

JointVector start_q() {
  JointVector q;
  q << 0.1, -0.2, 0.3, -0.4, 0.5, -0.6;
  return q;
}

class Loopback : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(hw.configure().ok);
    ASSERT_TRUE(hw.activate().ok);
  }
  LoopbackHardware hw{start_q()};
};

TEST_F(Loopback, ActivateStartsFromTheMeasuredPosition) {
  EXPECT_TRUE(hw.state().position_rad.isApprox(start_q()));
  EXPECT_TRUE(hw.command().position_rad.isApprox(start_q()));
  EXPECT_TRUE(hw.active());
  for (auto drive : hw.state().drive) {
    EXPECT_EQ(drive, DriveStatus::enabled);
  }
}

TEST_F(Loopback, StateFollowsTheLastWrittenCommandExactly) {
  JointVector q = start_q();
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(hw.read(Duration(k * 1'000'000), 1ms), ReturnType::ok);
    if (k > 0) {
      ASSERT_EQ(hw.state().position_rad, q);  // bit for bit
      ASSERT_EQ(hw.state().stamp, Duration(k * 1'000'000));
    }
    q[k % 6] += 0.001 * k;
    hw.command().position_rad = q;
    hw.command().velocity_ff_rad_s.setConstant(0.5);
    ASSERT_EQ(hw.write(Duration(k * 1'000'000), 1ms), ReturnType::ok);
  }
  EXPECT_DOUBLE_EQ(hw.state().velocity_rad_s[0], 0.5);
  EXPECT_EQ(hw.reads(), 100u);
  EXPECT_EQ(hw.writes(), 100u);
}

TEST_F(Loopback, ReadAndWriteAllocateNothing) {
  testing::AllocGuard guard;
  for (int k = 0; k < 1000; ++k) {
    (void)hw.read(Duration(k), 1ms);
    hw.command().position_rad[0] += 1e-4;
    (void)hw.write(Duration(k), 1ms);
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

TEST_F(Loopback, InjectedReadAndWriteErrorsCarryTheirReason) {
  hw.inject_read_error("node 3: heartbeat lost");
  EXPECT_EQ(hw.read(0ns, 1ms), ReturnType::error);
  EXPECT_STREQ(hw.error_message(), "node 3: heartbeat lost");
  hw.inject_read_error(nullptr);
  EXPECT_EQ(hw.read(0ns, 1ms), ReturnType::ok);
  EXPECT_STREQ(hw.error_message(), "");
  hw.inject_write_error("bus off");
  EXPECT_EQ(hw.write(0ns, 1ms), ReturnType::error);
  EXPECT_STREQ(hw.error_message(), "bus off");
}

TEST_F(Loopback, FrozenStampStopsAdvancing) {
  ASSERT_EQ(hw.read(5ms, 1ms), ReturnType::ok);
  hw.freeze_stamp(true);
  ASSERT_EQ(hw.read(9ms, 1ms), ReturnType::ok);
  EXPECT_EQ(hw.state().stamp, Duration(5ms));
  hw.freeze_stamp(false);
  ASSERT_EQ(hw.read(10ms, 1ms), ReturnType::ok);
  EXPECT_EQ(hw.state().stamp, Duration(10ms));
}

TEST_F(Loopback, NanAndOffsetAreAppliedToTheMeasuredJointOnly) {
  hw.inject_nan(2, true);
  hw.set_position_offset(4, 0.25);
  ASSERT_EQ(hw.read(0ns, 1ms), ReturnType::ok);
  EXPECT_TRUE(std::isnan(hw.state().position_rad[2]));
  EXPECT_DOUBLE_EQ(hw.state().position_rad[4], start_q()[4] + 0.25);
  EXPECT_DOUBLE_EQ(hw.state().position_rad[0], start_q()[0]);
  hw.inject_nan(2, false);
  hw.set_position_offset(4, 0.0);
  ASSERT_EQ(hw.read(0ns, 1ms), ReturnType::ok);
  EXPECT_TRUE(hw.state().position_rad.isApprox(start_q()));
}

TEST_F(Loopback, ReadDelayBusyWaitsAtLeastTheDelay) {
  hw.inject_read_delay(3ms);
  timespec a{}, b{};
  clock_gettime(CLOCK_MONOTONIC, &a);
  ASSERT_EQ(hw.read(0ns, 1ms), ReturnType::ok);
  clock_gettime(CLOCK_MONOTONIC, &b);
  const double elapsed = (b.tv_sec - a.tv_sec) + (b.tv_nsec - a.tv_nsec) * 1e-9;
  EXPECT_GE(elapsed, 3e-3);
}

TEST_F(Loopback, GripperReportsBusyThenDoneAndHoldsOnClose) {
  hw.set_gripper_range(0.14, 0.08);
  hw.gripper_command().action = GripperAction::close;
  ASSERT_EQ(hw.write(0ns, 1ms), ReturnType::ok);
  ASSERT_EQ(hw.read(1ms, 1ms), ReturnType::ok);
  EXPECT_FALSE(hw.gripper_state().done);
  ASSERT_EQ(hw.write(1ms, 1ms), ReturnType::ok);  // the same action again: no new busy
  ASSERT_EQ(hw.read(2ms, 1ms), ReturnType::ok);
  EXPECT_TRUE(hw.gripper_state().done);
  EXPECT_TRUE(hw.gripper_state().holding);
  EXPECT_DOUBLE_EQ(hw.gripper_state().opening_m, 0.08);

  hw.set_holds_on_close(false);
  hw.gripper_command().action = GripperAction::open;
  ASSERT_EQ(hw.write(2ms, 1ms), ReturnType::ok);
  ASSERT_EQ(hw.read(3ms, 1ms), ReturnType::ok);
  EXPECT_FALSE(hw.gripper_state().done);
  ASSERT_EQ(hw.read(4ms, 1ms), ReturnType::ok);
  EXPECT_TRUE(hw.gripper_state().done);
  EXPECT_FALSE(hw.gripper_state().holding);
  EXPECT_DOUBLE_EQ(hw.gripper_state().opening_m, 0.14);
  hw.gripper_command().action = GripperAction::close;
  ASSERT_EQ(hw.write(4ms, 1ms), ReturnType::ok);
  ASSERT_EQ(hw.read(5ms, 1ms), ReturnType::ok);
  ASSERT_EQ(hw.read(6ms, 1ms), ReturnType::ok);
  EXPECT_TRUE(hw.gripper_state().done);
  EXPECT_FALSE(hw.gripper_state().holding);  // closed on nothing
}

TEST(LoopbackLifecycle, ActivateBeforeConfigureFails) {
  LoopbackHardware hw;
  const Status status = hw.activate();
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("configure"), std::string::npos);
  EXPECT_STREQ(hw.name(), "loopback");
}

}  // namespace
}  // namespace kr210::hal
