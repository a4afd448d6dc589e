// Forward kinematics against the robot description's facts.
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace kr210::kinematics {
namespace {

TEST(Forward, ZeroPoseMatchesTheRobotDescription) {
  const RobotModel model = kr210_defaults();
  const Pose pose = forward(model, JointVector::Zero());
  // kr210.md: at q = 0 gripper_link is at (2.153, 0, 1.946) with the URDF orientation identity.
  EXPECT_NEAR(pose.translation().x(), 2.153, 1e-12);
  EXPECT_NEAR(pose.translation().y(), 0.0, 1e-12);
  EXPECT_NEAR(pose.translation().z(), 1.946, 1e-12);
  EXPECT_TRUE(pose.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12)) << pose.linear();
}

TEST(Forward, WristCentreAtZeroPose) {
  const RobotModel model = kr210_defaults();
  LinkFrames frames;
  forward_all(model, JointVector::Zero(), frames);
  // Frames 4, 5 and 6 share the wrist centre (1.85, 0, 1.946).
  for (int i = 3; i < kNumJoints; ++i) {
    const Eigen::Vector3d wc = frames.frames[static_cast<std::size_t>(i)].translation();
    EXPECT_NEAR(wc.x(), 1.85, 1e-12) << "frame " << i + 1;
    EXPECT_NEAR(wc.y(), 0.0, 1e-12) << "frame " << i + 1;
    EXPECT_NEAR(wc.z(), 1.946, 1e-12) << "frame " << i + 1;
  }
  EXPECT_TRUE(frames.frames[kNumJoints].isApprox(forward(model, JointVector::Zero()), 1e-15));
}

}  // namespace
}  // namespace kr210::kinematics
