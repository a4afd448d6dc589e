// CycleHookChain: order, the context later hooks see once one drives the arm, the first fault,
// and the simple on_cycle/on_cycle_state hooks run through the default update().
#include "kr210/control/hook_chain.hpp"

#include <gtest/gtest.h>

namespace kr210::control {
namespace {

class Recorder final : public CycleHook {
 public:
  Recorder(double add, bool drives, FaultReason fault = FaultReason::none)
      : add_(add), drives_(drives), fault_(fault) {}
  HookResult update(const CycleContext& ctx, const hal::JointState&,
                    JointState& setpoint) noexcept override {
    seen = ctx.motion;
    setpoint.q[0] = setpoint.q[0] * 10.0 + add_;
    HookResult r;
    r.fault.reason = fault_;
    r.message = fault_ == FaultReason::none ? nullptr : "recorder";
    return r;
  }
  [[nodiscard]] bool drives_motion() const noexcept override { return drives_; }
  MotionMode seen = MotionMode::holding;

 private:
  double add_;
  bool drives_;
  FaultReason fault_;
};

class Simple final : public CycleHook {
 public:
  void on_cycle_state(MotionMode motion, SafetyState) noexcept override { seen = motion; }
  void on_cycle(double t_s, const hal::JointState&, JointState& setpoint) noexcept override {
    setpoint.q[1] = t_s;
  }
  MotionMode seen = MotionMode::holding;
};

TEST(CycleHookChain, OrderContextAndFirstFault) {
  Recorder a(1.0, true), b(2.0, false, FaultReason::stream_timeout),
      c(3.0, false, FaultReason::collision);
  Simple d;
  CycleHookChain chain;
  chain.add(&a);
  chain.add(nullptr);
  chain.add(&b);
  chain.add(&c);
  chain.add(&d);
  EXPECT_THROW(chain.add(&a), std::length_error);
  CycleContext ctx;
  ctx.t_s = 0.25;
  hal::JointState measured;
  JointState sp;
  const HookResult r = chain.update(ctx, measured, sp);
  EXPECT_EQ(sp.q[0], 123.0);  // a, then b, then c
  EXPECT_EQ(sp.q[1], 0.25);   // d's on_cycle through the default update()
  EXPECT_EQ(r.fault.reason, FaultReason::stream_timeout);
  EXPECT_STREQ(r.message, "recorder");
  EXPECT_EQ(a.seen, MotionMode::idle);
  EXPECT_EQ(b.seen, MotionMode::streaming) << "a drives the arm: the later hooks stand aside";
  EXPECT_EQ(d.seen, MotionMode::streaming);
  EXPECT_TRUE(chain.drives_motion());
}

TEST(CycleHookChain, NobodyDrives) {
  Recorder a(1.0, false);
  CycleHookChain chain;
  chain.add(&a);
  CycleContext ctx;
  ctx.motion = MotionMode::sequence;
  hal::JointState measured;
  JointState sp;
  EXPECT_TRUE(chain.update(ctx, measured, sp).fault.ok());
  EXPECT_EQ(a.seen, MotionMode::sequence);
  EXPECT_FALSE(chain.drives_motion());
}

}  // namespace
}  // namespace kr210::control
