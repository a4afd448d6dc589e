// Geometric Jacobian against finite differences of FK, and the manipulability measure.
#include "kinematics_test_math.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace kr210::kinematics {
namespace {

using test::random_in_limits;

// Central differences of FK: linear velocity of the gripper point and angular velocity
// (vee of dR R^T) per unit joint rate.
Jacobian numeric_jacobian(const RobotModel& model, const JointVector& q) {
  constexpr double kStep = 1e-6;
  Jacobian j;
  for (int i = 0; i < kNumJoints; ++i) {
    JointVector plus = q;
    JointVector minus = q;
    plus[i] += kStep;
    minus[i] -= kStep;
    const Pose a = forward(model, plus);
    const Pose b = forward(model, minus);
    j.block<3, 1>(0, i) = (a.translation() - b.translation()) / (2.0 * kStep);
    const Eigen::Matrix3d dr = (a.linear() - b.linear()) / (2.0 * kStep);
    const Eigen::Matrix3d omega = dr * forward(model, q).linear().transpose();
    j.block<3, 1>(3, i) = Eigen::Vector3d(omega(2, 1), omega(0, 2), omega(1, 0));
  }
  return j;
}

TEST(Jacobian, MatchesFiniteDifferencesOfForwardKinematics) {
  const RobotModel model = kr210_defaults();
  std::mt19937_64 rng(42);
  for (int n = 0; n < 2000; ++n) {
    const JointVector q = random_in_limits(model, rng);
    const Jacobian analytic = jacobian(model, q);
    const Jacobian numeric = numeric_jacobian(model, q);
    ASSERT_LT((analytic - numeric).cwiseAbs().maxCoeff(), 1e-7)
        << "q " << q.transpose() << "\nanalytic\n"
        << analytic << "\nnumeric\n"
        << numeric;
  }
}

TEST(Jacobian, ZeroPoseByHand) {
  // At q = 0 joint_1 turns about base z: the gripper at (2.153, 0, 1.946) moves along +y at
  // 2.153 m/s per rad/s. joint_6 turns about the gripper x axis through the gripper point.
  const RobotModel model = kr210_defaults();
  const Jacobian j = jacobian(model, JointVector::Zero());
  EXPECT_NEAR(j(0, 0), 0.0, 1e-12);
  EXPECT_NEAR(j(1, 0), 2.153, 1e-12);
  EXPECT_NEAR(j(2, 0), 0.0, 1e-12);
  EXPECT_NEAR(j(5, 0), 1.0, 1e-12);
  EXPECT_NEAR((j.block<3, 1>(0, 5).norm()), 0.0, 1e-12);
  EXPECT_NEAR(j(3, 5), 1.0, 1e-12);
}

TEST(Manipulability, EqualsSqrtDetJJtAndVanishesAtSingularities) {
  const RobotModel model = kr210_defaults();
  std::mt19937_64 rng(43);
  for (int n = 0; n < 200; ++n) {
    const JointVector q = random_in_limits(model, rng);
    const Jacobian j = jacobian(model, q);
    const double expected = std::sqrt(std::max(0.0, (j * j.transpose()).determinant()));
    EXPECT_NEAR(manipulability(model, q), expected, 1e-9 * (1.0 + expected));
  }
  // q5 = 0 aligns joint_4 and joint_6: the Jacobian loses rank.
  const JointVector wrist = (JointVector() << 0.2, 0.3, -0.4, 0.5, 0.0, 0.6).finished();
  EXPECT_LT(manipulability(model, wrist), 1e-12);
  const JointVector regular = (JointVector() << 0.2, 0.3, -0.4, 0.5, 0.8, 0.6).finished();
  EXPECT_GT(manipulability(model, regular), 1e-2);
}

}  // namespace
}  // namespace kr210::kinematics
