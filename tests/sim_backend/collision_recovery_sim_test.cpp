// Recovery from a collision in the ODE world (issue 26): a PTP planned with no scene check drives
// link_4 into shelf board 2 and latches `collision`; acknowledge clears it once the arm has
// stopped although the contact lasts; the scene check then accepts only the way out, which runs
// without a new fault and ends the tolerated contact; pushing on into the board latches again.
#include "kr210/control/controller.hpp"
#include "kr210/control/scene_check.hpp"
#include "kr210/sim_backend/sim.hpp"

#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <numbers>

// A namespace of its own: the unity build puts this file beside collision_sim_test.cpp.
namespace collision_recovery {
namespace {

using kr210::testing::shipped::controller_config;
using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

using kr210::control::Controller;
using kr210::control::FaultReason;
using kr210::control::JointState;
using kr210::control::JointVector;
using kr210::control::SceneCheck;
using kr210::control::Trajectory;

constexpr double kDeg = std::numbers::pi / 180.0;
// Leaning far forward with the wrist folded up: link_4 comes down on board 2 (the collision test
// of collision_sim_test.cpp).
const JointVector kIntoBoard = (JointVector() << 0, 70, -50, 0, -90, 0).finished() * kDeg;

Trajectory ptp(const JointVector& from, const JointVector& to, double speed) {
  JointState start;
  start.q = from;
  Trajectory t;
  EXPECT_EQ(kr210::control::plan_ptp(robot().model.limits, start, to, speed, t),
            kr210::control::PlanStatus::ok);
  return t;
}

void run_for(Controller& c, double seconds) {
  const auto cycles = static_cast<std::uint64_t>(seconds / c.period_s());
  for (std::uint64_t i = 0; i < cycles && c.step(); ++i) {
  }
}

class CollisionRecoverySim : public ::testing::Test {
 protected:
  void SetUp() override {
    controller_.configure();
    controller_.activate();
    home_ = controller_.status().q_cmd;
    const Trajectory into = ptp(home_, kIntoBoard, 0.3);
    ASSERT_TRUE(controller_.submit(into).ok());
    run_for(controller_, into.duration_s() + 1.0);
    const auto s = controller_.status();
    ASSERT_EQ(s.fault.reason, FaultReason::collision) << s.fault.message.data();
    ASSERT_TRUE(s.at_rest());
  }
  void TearDown() override { controller_.shutdown(); }

  kr210::sim::SimBackend sim_{robot(), scene(), {}};
  Controller controller_{robot(), controller_config(), sim_};
  JointVector home_ = JointVector::Zero();
};

TEST_F(CollisionRecoverySim, AcknowledgedWhileTheContactLastsThenOnlyTheWayOutIsAccepted) {
  // The arm rests against the board: the contact lasts after the stop.
  EXPECT_TRUE(sim_.collision().active);
  ASSERT_TRUE(controller_.acknowledge_fault());
  run_for(controller_, 0.5);
  auto s = controller_.status();
  ASSERT_FALSE(s.fault.latched()) << s.fault.message.data();
  EXPECT_EQ(s.contact_tolerated, sim_.collision().active);

  // The scene check, from where the arm is: on into the board is refused as going closer, back
  // home is accepted.
  SceneCheck check(robot(), scene());
  const kr210::control::Carry carry =
      kr210::control::carry_at_opening(robot(), s.gripper.opening_m);
  EXPECT_FALSE(check.clearance(s.q_cmd, carry).clear);
  constexpr auto kLeave = kr210::control::StartWithin::may_leave;
  const auto on = check.check_path(ptp(s.q_cmd, kIntoBoard, 0.1), carry, kLeave);
  ASSERT_TRUE(on.has_value());
  EXPECT_TRUE(on->closer) << on->describe();
  const Trajectory out = ptp(s.q_cmd, home_, 0.1);
  ASSERT_FALSE(check.check_path(out, carry, kLeave).has_value());

  // The way out runs without a new fault, and ends the tolerated contact.
  ASSERT_TRUE(controller_.submit(out).ok());
  run_for(controller_, out.duration_s() + 0.5);
  s = controller_.status();
  EXPECT_FALSE(s.fault.latched()) << s.fault.message.data() << " t " << s.fault.t_s;
  EXPECT_FALSE(s.contact_tolerated);
  EXPECT_FALSE(sim_.collision().active);
  EXPECT_LT((s.q - home_).cwiseAbs().maxCoeff(), 2e-3);
  EXPECT_TRUE(check.clearance(s.q, carry).clear);
}

TEST_F(CollisionRecoverySim, PushingOnIntoTheContactLatchesAgain) {
  ASSERT_TRUE(controller_.acknowledge_fault());
  run_for(controller_, 0.2);
  ASSERT_FALSE(controller_.status().fault.latched());
  // Unchecked, on into the board: more than 5 mm deeper than it was latches `collision` again.
  const Trajectory on = ptp(controller_.status().q_cmd, kIntoBoard, 0.1);
  ASSERT_TRUE(controller_.submit(on).ok());
  run_for(controller_, on.duration_s() + 1.0);
  const auto s = controller_.status();
  EXPECT_EQ(s.fault.reason, FaultReason::collision) << s.fault.message.data();
  EXPECT_STREQ(s.fault.part.data(), "link_4");
}

}  // namespace
}  // namespace collision_recovery
