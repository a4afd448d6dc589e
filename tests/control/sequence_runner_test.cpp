// The per-cycle sequence runner: steps in order, gripper feedback, blended handovers, no
// allocation.
#include "alloc_guard.hpp"
#include "kr210/control/sequence.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kr210::control {
namespace {

constexpr double kRunnerPeriod = 1e-3;
using hal::GripperAction;
using StepAction = motion::GripperAction;

JointVector joints(double q1, double q2, double q3, double q4, double q5, double q6) {
  JointVector q;
  q << q1, q2, q3, q4, q5, q6;
  return q;
}

/// A gripper that takes `busy_cycles` to finish each new action and closes on an object or not.
struct FakeGripper {
  int busy_cycles = 200;
  bool object_present = true;
  GripperAction current = GripperAction::hold;
  int remaining = 0;
  hal::GripperState state{0.1, 0.0, true, false};
  bool respond = true;

  void step(const hal::GripperCommand& cmd) {
    if (cmd.action != GripperAction::hold && cmd.action != current) {
      current = cmd.action;
      remaining = busy_cycles;
      state.done = false;
      state.holding = false;
    }
    if (remaining > 0 && respond) {
      if (--remaining == 0) {
        state.done = true;
        state.holding = current == GripperAction::close && object_present;
      }
    }
  }
};

struct RunnerFixture {
  RobotModel model = kinematics::kr210_defaults();
  JointVector home = joints(0.0, 0.3, -0.3, 0.0, 0.8, 0.0);
  MotionSequence seq;

  Pose above() const {
    Pose p = kinematics::forward(model, joints(0.3, 0.4, -0.2, 0.0, 0.9, 0.0));
    return p;
  }
  Pose grasp() const {
    Pose p = above();
    p.translation().z() -= 0.2;
    return p;
  }
  void build() {
    seq.add_ptp_to_pose(above(), Phase::to_pregrasp);
    seq.add_lin(grasp(), Phase::approach);
    seq.add_gripper(StepAction::close, Phase::grasp);
    seq.add_lin(above(), Phase::lift);
    seq.add_ptp(joints(-0.5, 0.3, -0.3, 0.0, 0.8, 0.0), Phase::to_bin);
    seq.add_gripper(StepAction::open, Phase::release);
    seq.add_wait(0.1, Phase::release);
    seq.add_ptp(home, Phase::home);
  }
};

TEST(SequenceRunner, AnUnplannedSequenceFailsAndHoldsTheStart) {
  RunnerFixture f;
  f.build();
  Pose far = f.grasp();
  far.translation() = Eigen::Vector3d(5.0, 0.0, 1.0);
  f.seq.add_lin(far, Phase::retreat);
  ASSERT_FALSE(f.seq.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());
  SequenceRunner runner;
  runner.start(f.seq, 0.0);
  JointState sp;
  hal::GripperCommand cmd;
  EXPECT_EQ(runner.update(0.001, {}, sp, cmd), RunnerStatus::failed);
  EXPECT_EQ(runner.failure(), RunnerFailure::not_planned);
  EXPECT_EQ(sp.q, f.home);
}

TEST(SequenceRunner, RunnerExecutesInOrderWithContinuousSetpoints) {
  RunnerFixture f;
  f.build();
  ASSERT_TRUE(f.seq.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());
  SequenceRunner runner;
  FakeGripper gripper;
  JointState sp;
  JointState prev;
  prev.q = f.home;
  hal::GripperCommand cmd;
  runner.start(f.seq, 0.0);
  std::vector<Phase> phases;
  RunnerStatus status = RunnerStatus::running;
  int cycles = 0;
  const JointVector vmax = f.model.limits.velocity_rad_s;
  for (; cycles < 60000 && status != RunnerStatus::done && status != RunnerStatus::failed;
       ++cycles) {
    const double t = (cycles + 1) * kRunnerPeriod;
    if (phases.empty() || phases.back() != runner.current_phase()) {
      phases.push_back(runner.current_phase());
    }
    status = runner.update(t, gripper.state, sp, cmd);
    gripper.step(cmd);
    for (int i = 0; i < kNumJoints; ++i) {
      ASSERT_LE(std::fabs(sp.q[i] - prev.q[i]), vmax[i] * kRunnerPeriod * 1.001)
          << "cycle " << cycles;
    }
    prev = sp;
  }
  ASSERT_EQ(status, RunnerStatus::done) << to_string(runner.failure());
  EXPECT_EQ(sp.q, f.home);
  const std::vector<Phase> expected = {Phase::to_pregrasp, Phase::approach, Phase::grasp,
                                       Phase::lift,        Phase::to_bin,   Phase::release,
                                       Phase::home};
  EXPECT_EQ(phases, expected);
  // Motion and waits plus two gripper actions of 200 cycles each (and a cycle to see them start).
  const double expected_s = f.seq.motion_duration_s() + 2 * 0.2;
  EXPECT_NEAR(cycles * kRunnerPeriod, expected_s, 0.02);
}

/// Runs a sequence (no gripper steps) with the cycle grid offset from the step boundaries and
/// returns the largest |dq| per cycle over the velocity limit (1 = at the limit).
double run_and_measure_speed_ratio(const MotionSequence& seq, const RobotModel& model,
                                   double& duration_s) {
  SequenceRunner runner;
  JointState sp;
  JointState prev;
  prev.q = seq.start_q();
  hal::GripperCommand cmd;
  const double t0 = 0.37e-3;  // not on the grid of the step boundaries
  runner.start(seq, t0);
  RunnerStatus status = RunnerStatus::running;
  double worst = 0.0;
  int k = 1;
  for (; k < 100000 && status != RunnerStatus::done; ++k) {
    status = runner.update(t0 + k * kRunnerPeriod, {}, sp, cmd);
    for (int i = 0; i < kNumJoints; ++i) {
      worst = std::max(
          worst, std::fabs(sp.q[i] - prev.q[i]) / (model.limits.velocity_rad_s[i] * kRunnerPeriod));
    }
    prev = sp;
  }
  duration_s = k * kRunnerPeriod;
  return worst;
}

TEST(SequenceRunner, BlendedPtpPassesTheViaWithoutStoppingWithinTheLimits) {
  RunnerFixture f;
  const JointVector via = joints(0.8, 0.2, -0.2, 0.5, 0.8, 0.3);
  const JointVector goal = joints(1.6, 0.1, 0.2, 0.9, 0.5, 0.6);
  MotionSequence exact;
  exact.add_ptp(via, Phase::to_bin);
  exact.add_ptp(goal, Phase::to_bin);
  ASSERT_TRUE(exact.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());
  MotionSequence blended;
  blended.add_ptp(via, Phase::to_bin, 0.3);
  blended.add_ptp(goal, Phase::to_bin);
  ASSERT_TRUE(blended.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());

  ASSERT_TRUE(blended.step(0).blended);
  EXPECT_FALSE(exact.step(0).blended);
  const Trajectory& first = blended.step(0).trajectory;
  const Trajectory& second = blended.step(1).trajectory;
  // Handed over 0.3 s early, moving, and the next move starts exactly there.
  EXPECT_NEAR(first.duration_s(), exact.step(0).trajectory.duration_s() - 0.3, 1e-9);
  EXPECT_GT(first.end_state().qd.cwiseAbs().maxCoeff(), 0.1);
  EXPECT_LE((second.start_state().q - first.end_state().q).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((second.start_state().qd - first.end_state().qd).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(blended.end_q(), goal);
  // Shorter than stopping at the via, and it passes near the via (a cut corner, not a detour).
  EXPECT_LT(blended.motion_duration_s(), exact.motion_duration_s() - 0.1);
  double nearest = 1e9;
  for (double t = 0.0; t <= second.duration_s(); t += 1e-3) {
    JointState s;
    second.sample(t, s);
    nearest = std::min(nearest, (s.q - via).norm());
  }
  EXPECT_LT(nearest, 0.3);

  // Run on a cycle grid that does not meet the handover: no cycle moves faster than the limit
  // (holding the handover state for a cycle and then catching up would).
  double exact_s = 0.0;
  double blended_s = 0.0;
  EXPECT_LE(run_and_measure_speed_ratio(exact, f.model, exact_s), 1.001);
  EXPECT_LE(run_and_measure_speed_ratio(blended, f.model, blended_s), 1.001);
  EXPECT_LT(blended_s, exact_s - 0.1);
}

TEST(SequenceRunner, ClosingOnNothingFails) {
  RunnerFixture f;
  f.build();
  ASSERT_TRUE(f.seq.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());
  SequenceRunner runner;
  FakeGripper gripper;
  gripper.object_present = false;
  JointState sp;
  hal::GripperCommand cmd;
  runner.start(f.seq, 0.0);
  RunnerStatus status = RunnerStatus::running;
  for (int k = 1; k < 60000 && status != RunnerStatus::done && status != RunnerStatus::failed;
       ++k) {
    status = runner.update(k * kRunnerPeriod, gripper.state, sp, cmd);
    gripper.step(cmd);
  }
  EXPECT_EQ(status, RunnerStatus::failed);
  EXPECT_EQ(runner.failure(), RunnerFailure::grasp_missed);
  EXPECT_EQ(runner.current_step(), 2);
  // It keeps holding the last setpoint (the grasp pose).
  JointState again;
  EXPECT_EQ(runner.update(100.0, gripper.state, again, cmd), RunnerStatus::failed);
  EXPECT_EQ(again.q, f.seq.step(1).trajectory.end_state().q);
  EXPECT_EQ(again.qd, JointVector::Zero());
}

TEST(SequenceRunner, SilentGripperTimesOutAfterItsTimeoutNotBefore) {
  RunnerFixture f;
  f.seq.add_gripper(StepAction::close, Phase::grasp);
  ASSERT_TRUE(f.seq.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());
  SequenceRunner runner;
  runner.gripper_timeout_s = 2.0;
  FakeGripper gripper;
  gripper.respond = false;
  JointState sp;
  hal::GripperCommand cmd;
  runner.start(f.seq, 10.0);
  int k = 1;
  RunnerStatus status = RunnerStatus::running;
  for (; k < 10000 && status == RunnerStatus::running; ++k) {
    status = runner.update(10.0 + k * kRunnerPeriod, gripper.state, sp, cmd);
    EXPECT_EQ(cmd.action, GripperAction::close);
    gripper.step(cmd);
  }
  EXPECT_EQ(status, RunnerStatus::failed);
  EXPECT_EQ(runner.failure(), RunnerFailure::gripper_timeout);
  EXPECT_NEAR((k - 1) * kRunnerPeriod, 2.0, 2.5e-3);
}

TEST(SequenceRunner, DroppingTheObjectWhileCarryingFails) {
  RunnerFixture f;
  f.build();
  ASSERT_TRUE(f.seq.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());
  SequenceRunner runner;
  FakeGripper gripper;
  JointState sp;
  hal::GripperCommand cmd;
  runner.start(f.seq, 0.0);
  RunnerStatus status = RunnerStatus::running;
  for (int k = 1; k < 60000 && status != RunnerStatus::done && status != RunnerStatus::failed;
       ++k) {
    if (runner.current_phase() == Phase::lift && runner.step_elapsed_s() > 0.1) {
      gripper.state.holding = false;  // slipped out
    }
    status = runner.update(k * kRunnerPeriod, gripper.state, sp, cmd);
    gripper.step(cmd);
  }
  EXPECT_EQ(status, RunnerStatus::failed);
  EXPECT_EQ(runner.failure(), RunnerFailure::object_lost);
  EXPECT_EQ(runner.current_step(), 3);
}

TEST(SequenceRunner, RunnerUpdateAllocatesNothing) {
  RunnerFixture f;
  f.build();
  ASSERT_TRUE(f.seq.plan(f.model, f.home, 1.0, kRunnerPeriod).ok());
  SequenceRunner runner;
  FakeGripper gripper;
  JointState sp;
  hal::GripperCommand cmd;
  RunnerStatus status = RunnerStatus::running;
  int k = 1;
  {
    kr210::testing::AllocGuard guard;
    runner.start(f.seq, 0.0);
    for (; k < 60000 && status != RunnerStatus::done && status != RunnerStatus::failed; ++k) {
      status = runner.update(k * kRunnerPeriod, gripper.state, sp, cmd);
      gripper.step(cmd);
    }
    EXPECT_EQ(guard.allocations(), 0u);
  }
  EXPECT_EQ(status, RunnerStatus::done);
}

}  // namespace
}  // namespace kr210::control
