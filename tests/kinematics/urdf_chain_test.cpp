// The DH forward kinematics plus the DH-to-URDF correction agree with a chain built from the
// URDF joint origins and axes (typed here from kr210.md, independent of the DH table and of the
// robot file) and with the robot file's own URDF chain.
#include "kinematics_test_math.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace kr210::kinematics {
namespace {

using test::rotation_error;

// kr210.md section 1, kr210.urdf.xacro: every origin has rpy 0.
Pose urdf_chain(const JointVector& q) {
  const Eigen::Vector3d origins[7] = {{0, 0, 0.33},      {0.35, 0, 0.42}, {0, 0, 1.25},
                                      {0.96, 0, -0.054}, {0.54, 0, 0},    {0.193, 0, 0},
                                      {0.11, 0, 0}};
  const Eigen::Vector3d axes[6] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                   Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX(),
                                   Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX()};
  Pose t = Pose::Identity();
  for (int i = 0; i < 6; ++i) {
    t = t * Eigen::Translation3d(origins[i]) * Eigen::AngleAxisd(q[i], axes[i]);
  }
  return t * Eigen::Translation3d(origins[6]);
}

TEST(UrdfChain, AgreesWithDhForwardKinematics) {
  const RobotModel model = kr210_defaults();
  const config::RobotConfig robot = config::load_robot(config::default_robot_path());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> wide(-2.0 * kPi, 2.0 * kPi);
  // 100,000 in optimised builds; the unoptimised sanitizer build runs a twentieth (a minute less).
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
  constexpr int kConfigurations = 100'000;
#else
  constexpr int kConfigurations = 5'000;
#endif
  for (int n = 0; n < kConfigurations; ++n) {
    JointVector q;
    for (int i = 0; i < kNumJoints; ++i) {
      q[i] = wide(rng);
    }
    const Pose dh = forward(model, q);
    const Pose urdf = urdf_chain(q);
    ASSERT_LT((dh.translation() - urdf.translation()).norm(), 1e-9) << q.transpose();
    ASSERT_LT(rotation_error(dh.linear(), urdf.linear()), 1e-9) << q.transpose();
    const Pose file = config::urdf_forward(robot, q);
    ASSERT_LT((file.translation() - urdf.translation()).norm(), 1e-12) << q.transpose();
    ASSERT_LT(rotation_error(file.linear(), urdf.linear()), 1e-12) << q.transpose();
  }
}

TEST(UrdfChain, LinkFramesSitOnTheUrdfJointAxes) {
  // DH frame i's origin lies on URDF joint i's axis and its z axis is that axis (up to sign):
  // the Jacobian relies on it.
  const RobotModel model = kr210_defaults();
  const JointVector q = (JointVector() << 0.3, -0.2, 0.4, 1.0, -0.7, 0.2).finished();
  LinkFrames frames;
  forward_all(model, q, frames);
  const Eigen::Vector3d origins[6] = {{0, 0, 0.33},      {0.35, 0, 0.42}, {0, 0, 1.25},
                                      {0.96, 0, -0.054}, {0.54, 0, 0},    {0.193, 0, 0}};
  const Eigen::Vector3d axes[6] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                   Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX(),
                                   Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX()};
  Pose t = Pose::Identity();
  for (int i = 0; i < kNumJoints; ++i) {
    t = t * Eigen::Translation3d(origins[i]) * Eigen::AngleAxisd(q[i], axes[i]);
    const Eigen::Vector3d urdf_axis = t.linear() * axes[i];
    const Pose& frame = frames.frames[static_cast<std::size_t>(i)];
    EXPECT_NEAR(std::abs(frame.linear().col(2).dot(urdf_axis)), 1.0, 1e-12) << "joint " << i + 1;
    // Same sign: a positive joint rate turns both the same way.
    EXPECT_GT(frame.linear().col(2).dot(urdf_axis), 0.0) << "joint " << i + 1;
    const Eigen::Vector3d offset = frame.translation() - t.translation();
    EXPECT_NEAR(offset.cross(urdf_axis).norm(), 0.0, 1e-12) << "joint " << i + 1;
  }
}

TEST(UrdfChain, EveryDhLinkFrameIsItsUrdfLinkFrameTimesAConstant) {
  // Both frames are fixed to the same rigid link, so T_dh^-1 T_urdf must not depend on q.
  const RobotModel model = kr210_defaults();
  const config::RobotConfig robot = config::load_robot(config::default_robot_path());
  std::array<Pose, 8> urdf;
  LinkFrames dh;
  config::urdf_link_frames(robot, JointVector::Zero(), urdf);
  forward_all(model, JointVector::Zero(), dh);
  std::array<Pose, kNumJoints> constant;
  for (std::size_t i = 0; i < constant.size(); ++i) {
    constant[i] = dh.frames[i].inverse() * urdf[i + 1];
  }
  EXPECT_TRUE(dh.frames[kNumJoints].isApprox(urdf[7], 1e-12));
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> wide(-2.0 * kPi, 2.0 * kPi);
  for (int n = 0; n < 10'000; ++n) {
    JointVector q;
    for (int i = 0; i < kNumJoints; ++i) {
      q[i] = wide(rng);
    }
    config::urdf_link_frames(robot, q, urdf);
    forward_all(model, q, dh);
    for (std::size_t i = 0; i < constant.size(); ++i) {
      const Pose relative = dh.frames[i].inverse() * urdf[i + 1];
      ASSERT_LT((relative.matrix() - constant[i].matrix()).cwiseAbs().maxCoeff(), 1e-9)
          << "link_" << i + 1 << " at q " << q.transpose();
    }
    ASSERT_LT((dh.frames[kNumJoints].matrix() - urdf[7].matrix()).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Opw, ParametersDerivedFromTheDhTableMatchTheReference) {
  // kr210.md section 2: a1 = 0.35, a2 = +0.054, b = 0, c1 = 0.75, c2 = 1.25, c3 = 1.5,
  // c4 = 0.303, offsets [0, 0, -pi/2, 0, 0, 0].
  const std::optional<OpwParameters> p = opw_parameters(kr210_defaults());
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ(p->a1_m, 0.35);
  EXPECT_DOUBLE_EQ(p->a2_m, 0.054);
  EXPECT_DOUBLE_EQ(p->b_m, 0.0);
  EXPECT_DOUBLE_EQ(p->c1_m, 0.75);
  EXPECT_DOUBLE_EQ(p->c2_m, 1.25);
  EXPECT_DOUBLE_EQ(p->c3_m, 1.5);
  EXPECT_DOUBLE_EQ(p->c4_m, 0.303);
  const JointVector offsets = (JointVector() << 0, 0, -kPi / 2.0, 0, 0, 0).finished();
  EXPECT_LT((p->offsets_rad - offsets).cwiseAbs().maxCoeff(), 1e-15) << p->offsets_rad.transpose();
}

TEST(Rpy, FromRotationInvertsRotationFromRpy) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> pitch(-kPi / 2.0 + 1e-3, kPi / 2.0 - 1e-3);
  for (int n = 0; n < 10'000; ++n) {
    const Eigen::Vector3d rpy(angle(rng), pitch(rng), angle(rng));
    const Eigen::Matrix3d r = rotation_from_rpy(rpy.x(), rpy.y(), rpy.z());
    const Eigen::Matrix3d expected = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                                         .toRotationMatrix();
    ASSERT_TRUE(r.isApprox(expected, 1e-14));
    ASSERT_LT((rpy_from_rotation(r) - rpy).cwiseAbs().maxCoeff(), 1e-9) << rpy.transpose();
  }
  // Gimbal lock: the rotation is still reproduced.
  const Eigen::Matrix3d locked = rotation_from_rpy(0.4, kPi / 2.0, -0.3);
  const Eigen::Vector3d back = rpy_from_rotation(locked);
  EXPECT_TRUE(rotation_from_rpy(back.x(), back.y(), back.z()).isApprox(locked, 1e-12));
}

}  // namespace
}  // namespace kr210::kinematics
