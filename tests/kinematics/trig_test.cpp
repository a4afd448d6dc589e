// The kinematics' own sine and cosine (kinematics/src/trig.hpp) and the FK fast path built on
// them, against std::sin/std::cos and a plain product of the DH row transforms.
#include "trig.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace kr210::kinematics {
namespace {

// Bounded-argument sine and cosine are within 2 ulp of 1 (4.4e-16) of libm over the joint range
// and far beyond it.
TEST(Trig, SinCosAgreesWithLibmOverAWideRange) {
  RobotModel model = kr210_defaults();
  for (auto& row : model.joints) {
    row.theta_offset_rad = 0.0;
  }
  double worst = 0.0;
  double worst_at = 0.0;
  for (double x = -50.0; x < 50.0; x += 0.000731) {
    JointVector q;
    q << x, -x, x * 0.5, x + 1e-3, x * 0.01, -x * 0.3;
    detail::SinCos out[kNumJoints];
    detail::sincos_joints(model.joints, q, out);
    for (int i = 0; i < kNumJoints; ++i) {
      const double error =
          std::max(std::abs(out[i].s - std::sin(q[i])), std::abs(out[i].c - std::cos(q[i])));
      if (error > worst) {
        worst = error;
        worst_at = q[i];
      }
    }
  }
  EXPECT_LE(worst, 4.5e-16) << "at x = " << worst_at;
}

TEST(Trig, QuarterTurnOffsetsAreExactAndOthersAreAdded) {
  RobotModel model = kr210_defaults();
  model.joints[0].theta_offset_rad = kPi / 2.0;
  model.joints[1].theta_offset_rad = -kPi / 2.0;
  model.joints[2].theta_offset_rad = kPi;
  model.joints[3].theta_offset_rad = 0.25;  // not a quarter turn
  model.joints[4].theta_offset_rad = -kPi;
  model.joints[5].theta_offset_rad = 0.0;
  detail::SinCos out[kNumJoints];
  detail::sincos_joints(model.joints, JointVector::Zero(), out);
  EXPECT_EQ(out[0].s, 1.0);
  EXPECT_EQ(out[0].c, 0.0);
  EXPECT_EQ(out[1].s, -1.0);
  EXPECT_EQ(out[1].c, 0.0);
  EXPECT_EQ(out[2].s, 0.0);
  EXPECT_EQ(out[2].c, -1.0);
  EXPECT_NEAR(out[3].s, std::sin(0.25), 2e-16);
  EXPECT_NEAR(out[3].c, std::cos(0.25), 2e-16);
  EXPECT_EQ(out[4].c, -1.0);
  EXPECT_EQ(out[5].s, 0.0);
  EXPECT_EQ(out[5].c, 1.0);

  const JointVector q = JointVector::Constant(0.7);
  detail::sincos_joints(model.joints, q, out);
  for (int i = 0; i < kNumJoints; ++i) {
    const double theta = q[i] + model.joints[static_cast<std::size_t>(i)].theta_offset_rad;
    EXPECT_NEAR(out[i].s, std::sin(theta), 4.5e-16) << "joint " << i;
    EXPECT_NEAR(out[i].c, std::cos(theta), 4.5e-16) << "joint " << i;
  }
}

// Beyond the bounded reduction, and for NaN, every joint takes libm's values.
TEST(Trig, HugeAndNonFiniteAnglesFallBackToLibm) {
  const RobotModel model = kr210_defaults();
  JointVector q;
  q << 0.3, 1e6, -2.0, 1e300, 0.1, 0.2;
  detail::SinCos out[kNumJoints];
  detail::sincos_joints(model.joints, q, out);
  for (int i = 0; i < kNumJoints; ++i) {
    const double theta = q[i] + model.joints[static_cast<std::size_t>(i)].theta_offset_rad;
    EXPECT_EQ(out[i].s, std::sin(theta)) << "joint " << i;
    EXPECT_EQ(out[i].c, std::cos(theta)) << "joint " << i;
  }
  q[2] = std::numeric_limits<double>::quiet_NaN();
  detail::sincos_joints(model.joints, q, out);
  EXPECT_TRUE(std::isnan(out[2].s));
  EXPECT_TRUE(std::isnan(out[2].c));
  EXPECT_EQ(out[0].s, std::sin(0.3));
}

// The IK's atan2 is within 2 ulp of pi (4.5e-16) of libm in all four quadrants, near the axes
// and the diagonals (the reduction's interval boundaries), and at the signed zeros exactly.
TEST(Trig, Atan2AgreesWithLibm) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> coordinate(-3.0, 3.0);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  double worst = 0.0;
  for (int n = 0; n < 200000; ++n) {
    double y = coordinate(rng);
    double x = coordinate(rng);
    if (n % 3 == 0) {  // on a ray, including tan(pi/16) and tan(3pi/16) boundaries
      const double a = angle(rng);
      const double r = std::abs(coordinate(rng)) + 1e-3;
      y = r * std::sin(a);
      x = r * std::cos(a);
    }
    if (n % 7 == 0) {
      y *= 1e-9;  // near the x axis
    }
    if (n % 11 == 0) {
      x *= 1e-9;  // near the y axis
    }
    const double r = detail::atan2_fast(y, x);
    worst = std::max(worst, std::abs(r - std::atan2(y, x)));
  }
  EXPECT_LE(worst, 4.5e-16);
  const double zero = 0.0;
  for (const double y : {zero, -zero, 1.0, -1.0}) {
    for (const double x : {zero, -zero, 1.0, -1.0}) {
      EXPECT_EQ(detail::atan2_fast(y, x), std::atan2(y, x)) << "atan2(" << y << ", " << x << ")";
      EXPECT_EQ(std::signbit(detail::atan2_fast(y, x)), std::signbit(std::atan2(y, x)));
    }
  }
  const double tiny = std::numeric_limits<double>::denorm_min();
  EXPECT_EQ(detail::atan2_fast(tiny, 1.0), std::atan2(tiny, 1.0));
  EXPECT_EQ(detail::atan2_fast(1.0, -tiny), std::atan2(1.0, -tiny));
}

// The product of dh_transform over the rows, the way the table is defined.
Pose chain_product(const RobotModel& model, const JointVector& q) {
  Pose t = Pose::Identity();
  for (int i = 0; i < kNumJoints; ++i) {
    t = t * dh_transform(model.joints[static_cast<std::size_t>(i)], q[i]);
  }
  t = t * dh_transform(model.tool, 0.0);
  t.linear() = t.linear() * model.dh_to_urdf;
  return t;
}

void expect_forward_is_the_chain_product(const RobotModel& model) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> angle(-2.0 * kPi, 2.0 * kPi);
  for (int n = 0; n < 2000; ++n) {
    JointVector q;
    for (int i = 0; i < kNumJoints; ++i) {
      q[i] = angle(rng);
    }
    const Pose fast = forward(model, q);
    const Pose plain = chain_product(model, q);
    ASSERT_LT((fast.matrix() - plain.matrix()).cwiseAbs().maxCoeff(), 1e-12) << q.transpose();
    LinkFrames frames;
    forward_all(model, q, frames);
    ASSERT_LT((frames.frames[kNumJoints].matrix() - plain.matrix()).cwiseAbs().maxCoeff(), 1e-12);
    // Every link frame is the product of the rows up to it.
    Pose t = Pose::Identity();
    for (int i = 0; i < kNumJoints; ++i) {
      t = t * dh_transform(model.joints[static_cast<std::size_t>(i)], q[i]);
      const std::size_t f = static_cast<std::size_t>(i);
      ASSERT_LT((frames.frames[f].matrix() - t.matrix()).cwiseAbs().maxCoeff(), 1e-12)
          << "frame " << i + 1;
    }
  }
}

// The KR210 itself: forward() takes the closed form, forward_all() the straight-line chain.
TEST(Trig, ForwardIsTheProductOfTheDhRows) {
  expect_forward_is_the_chain_product(kr210_defaults());
}

// The KR210's twists take the closed form whatever the lengths and offsets: here a length along
// x and along z in every row, offsets that are not quarter turns (joints 2 and 3 share a trig
// lane there, with the sum of their offsets) and a tool that also moves along x.
TEST(Trig, ForwardOfKr210TwistsWithOtherLengthsAndOffsetsIsTheProductOfTheDhRows) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> length(-0.4, 0.4);
  std::uniform_real_distribution<double> offset(-1.0, 1.0);
  for (int n = 0; n < 5; ++n) {
    RobotModel model = kr210_defaults();
    for (auto& row : model.joints) {
      row.a_m += length(rng);
      row.d_m += length(rng);
      row.theta_offset_rad += offset(rng);
    }
    model.tool.a_m = length(rng);
    model.tool.d_m += length(rng);
    SCOPED_TRACE(::testing::Message() << "model " << n);
    expect_forward_is_the_chain_product(model);
  }
}

// A joint beyond the bounded trig takes libm's sine and cosine through the chain, in every
// lane; a joint that is not a number gives a rotation that is not one either.
TEST(Trig, ForwardOfJointsBeyondTheBoundedTrigIsTheProductOfTheDhRows) {
  const RobotModel model = kr210_defaults();
  JointVector q;
  q << 0.3, -0.2, 0.4, 0.1, 0.5, -0.6;
  for (int i = 0; i < kNumJoints; ++i) {
    JointVector far = q;
    far[i] = 2e5 + i;
    const Pose fast = forward(model, far);
    const Pose plain = chain_product(model, far);
    EXPECT_LT((fast.matrix() - plain.matrix()).cwiseAbs().maxCoeff(), 1e-12) << "joint " << i;
    JointVector nan = q;
    nan[i] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_TRUE(forward(model, nan).linear().hasNaN()) << "joint " << i;
  }
}

// A twist of -0.0 is not the KR210's 0 by its bits: that row takes the general chain (forward()
// and forward_all() alike), with the same result.
TEST(Trig, ForwardWithNegativeZeroTwistsIsTheProductOfTheDhRows) {
  RobotModel model = kr210_defaults();
  model.joints[2].alpha_rad = -0.0;
  expect_forward_is_the_chain_product(model);
  model = kr210_defaults();
  model.tool.alpha_rad = -0.0;
  expect_forward_is_the_chain_product(model);
}

// Any other table takes the general chain: twists that are not right angles, a tool twist and
// offset, a translation in every row.
TEST(Trig, ForwardOfAnotherTableIsTheProductOfItsDhRows) {
  RobotModel model = kr210_defaults();
  model.joints[2].alpha_rad = 0.3;
  model.joints[4].alpha_rad = -1.1;
  model.joints[5].a_m = 0.02;
  model.joints[4].d_m = 0.05;
  model.joints[3].theta_offset_rad = 0.4;
  model.tool = {0.2, 0.01, 0.303, 0.5};
  expect_forward_is_the_chain_product(model);
}

// The KR210's twists with a DH-to-URDF rotation that is not made of right angles.
TEST(Trig, ForwardWithAnyUrdfRotationIsTheProductOfTheDhRows) {
  RobotModel model = kr210_defaults();
  model.dh_to_urdf = rotation_from_rpy(0.1, -0.2, 0.3);
  expect_forward_is_the_chain_product(model);
}

// Right-angle tool twists and corrections other than the KR210's: each permutes and negates
// frame 6's axes in its own way (the exact 0 and 1 entries of sincos_exact at work).
TEST(Trig, ForwardWithOtherRightAngleRotationsIsTheProductOfTheDhRows) {
  constexpr double kHalfPi = kPi / 2.0;
  for (const double tool_twist : {kHalfPi, -kHalfPi, kPi}) {
    for (const double tool_theta : {0.0, kHalfPi, -kHalfPi, kPi}) {
      for (const Eigen::Vector3d& rpy :
           {Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(kHalfPi, 0.0, kPi),
            Eigen::Vector3d(-kHalfPi, kHalfPi, 0.0), Eigen::Vector3d(kPi, -kHalfPi, kHalfPi)}) {
        RobotModel model = kr210_defaults();
        model.tool = {tool_twist, 0.02, 0.303, tool_theta};
        model.dh_to_urdf = rotation_from_rpy(rpy.x(), rpy.y(), rpy.z());
        SCOPED_TRACE(::testing::Message() << "tool twist " << tool_twist << ", tool theta "
                                          << tool_theta << ", rpy " << rpy.transpose());
        expect_forward_is_the_chain_product(model);
      }
    }
  }
}

}  // namespace
}  // namespace kr210::kinematics
