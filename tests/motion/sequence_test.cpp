// Motion sequences: planning up front with the failing step named.
#include "joints.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/motion/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kr210::motion {
namespace {

constexpr double kSequencePeriod = 1e-3;

using test::joints;

struct SequenceFixture {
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
    seq.add_gripper(GripperAction::close, Phase::grasp);
    seq.add_lin(above(), Phase::lift);
    seq.add_ptp(joints(-0.5, 0.3, -0.3, 0.0, 0.8, 0.0), Phase::to_bin);
    seq.add_gripper(GripperAction::open, Phase::release);
    seq.add_wait(0.1, Phase::release);
    seq.add_ptp(home, Phase::home);
  }
};

TEST(Sequence, PlansEveryStepChainingEndStates) {
  SequenceFixture f;
  f.build();
  const SequencePlan plan = f.seq.plan(f.model, f.home, 1.0, kSequencePeriod);
  ASSERT_TRUE(plan.ok()) << plan.reason;
  ASSERT_TRUE(f.seq.planned());
  JointVector q = f.home;
  for (int i = 0; i < f.seq.size(); ++i) {
    const Trajectory& t = f.seq.step(i).trajectory;
    EXPECT_LE((t.start_state().q - q).cwiseAbs().maxCoeff(), 1e-12) << "step " << i;
    q = t.end_state().q;
  }
  EXPECT_EQ(q, f.home);
  const Pose at_grasp = kinematics::forward(f.model, f.seq.step(1).trajectory.end_state().q);
  EXPECT_LE((at_grasp.translation() - f.grasp().translation()).norm(), 1e-9);
}

TEST(Sequence, UnreachableStepIsRefusedBeforeAnyMotion) {
  SequenceFixture f;
  f.build();
  Pose far = f.grasp();
  far.translation() = Eigen::Vector3d(5.0, 0.0, 1.0);
  f.seq.add_lin(far, Phase::retreat);
  const SequencePlan plan = f.seq.plan(f.model, f.home, 1.0, kSequencePeriod);
  EXPECT_EQ(plan.status, PlanStatus::unreachable);
  EXPECT_EQ(plan.failed_step, 8);
  EXPECT_EQ(plan.phase, Phase::retreat);
  EXPECT_NE(plan.reason.find("out of reach"), std::string::npos) << plan.reason;
  EXPECT_FALSE(f.seq.planned());
}

TEST(Sequence, PtpTargetOutsideLimitsNamesTheJoint) {
  SequenceFixture f;
  f.seq.add_ptp(joints(0.0, 0.0, 0.0, 0.0, 3.0, 0.0), Phase::user_motion);
  const SequencePlan plan = f.seq.plan(f.model, f.home, 1.0, kSequencePeriod);
  EXPECT_EQ(plan.status, PlanStatus::invalid_input);
  EXPECT_EQ(plan.failed_step, 0);
  EXPECT_NE(plan.reason.find("joint 5"), std::string::npos) << plan.reason;
}

TEST(Sequence, BlendIsIgnoredBeforeANonPtpStepAndMustBeFinite) {
  SequenceFixture f;
  MotionSequence seq;
  seq.add_ptp_to_pose(f.above(), Phase::to_pregrasp, 0.3);
  seq.add_lin(f.grasp(), Phase::approach);  // a LIN starts at rest: exact stop before it
  ASSERT_TRUE(seq.plan(f.model, f.home, 1.0, kSequencePeriod).ok());
  EXPECT_FALSE(seq.step(0).blended);
  EXPECT_EQ(seq.step(0).trajectory.end_state().qd, JointVector::Zero());

  for (const double bad : {-0.1, std::nan("")}) {
    MotionSequence wrong;
    wrong.add_ptp(joints(0.5, 0.2, 0.0, 0.0, 0.8, 0.0), Phase::to_bin, bad);
    const SequencePlan plan = wrong.plan(f.model, f.home, 1.0, kSequencePeriod);
    EXPECT_EQ(plan.status, PlanStatus::invalid_input) << bad;
    EXPECT_NE(plan.reason.find("blend"), std::string::npos) << plan.reason;
  }
}

}  // namespace
}  // namespace kr210::motion
