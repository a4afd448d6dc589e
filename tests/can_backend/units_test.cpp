// Joint unit conversion: round trips, direction and offset, overflow is an error.
#include "kr210/can_backend/units.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "alloc_guard.hpp"

using namespace kr210::can_backend;

namespace {
kr210::config::CanNodeConfig node(double cpt, double gear, int dir, std::int64_t zero) {
  kr210::config::CanNodeConfig n;
  n.counts_per_motor_turn = cpt;
  n.gear_ratio = gear;
  n.direction = dir;
  n.zero_offset_counts = zero;
  return n;
}
}  // namespace

TEST(Units, OneJointTurnIsCountsTimesGear) {
  const JointScale s = make_joint_scale(node(4096, 100, 1, 0));
  std::int32_t c = 0;
  ASSERT_EQ(position_to_counts(s, 2.0 * std::numbers::pi, c), UnitStatus::ok);
  EXPECT_EQ(c, 409600);
  EXPECT_NEAR(counts_to_position(s, 409600), 2.0 * std::numbers::pi, 1e-12);
  ASSERT_EQ(velocity_to_counts(s, std::numbers::pi, c), UnitStatus::ok);
  EXPECT_EQ(c, 204800);
  EXPECT_NEAR(counts_to_velocity(s, 204800), std::numbers::pi, 1e-12);
}

TEST(Units, DirectionAndZeroOffset) {
  const JointScale s = make_joint_scale(node(1000, 2.0 * std::numbers::pi, -1, 5000));
  // counts_per_rad = 1000: +0.5 rad with direction -1 is 5000 - 500.
  std::int32_t c = 0;
  ASSERT_EQ(position_to_counts(s, 0.5, c), UnitStatus::ok);
  EXPECT_EQ(c, 4500);
  EXPECT_NEAR(counts_to_position(s, 4500), 0.5, 1e-12);
  EXPECT_NEAR(counts_to_position(s, 5000), 0.0, 1e-15);
  // The offset subtraction happens in 64 bits.
  const JointScale far = make_joint_scale(node(1000, 2.0 * std::numbers::pi, 1, -2'000'000'000));
  EXPECT_NEAR(counts_to_position(far, 2'000'000'000), 4'000'000.0, 1e-6);
}

TEST(Units, RoundTripWithinHalfACount) {
  const JointScale s = make_joint_scale(node(1 << 20, 160, 1, 12345));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> q(-6.1, 6.1);
  for (int i = 0; i < 10000; ++i) {
    const double rad = q(rng);
    std::int32_t c = 0;
    ASSERT_EQ(position_to_counts(s, rad, c), UnitStatus::ok);
    EXPECT_LE(std::abs(counts_to_position(s, c) - rad), 0.5 / s.counts_per_rad + 1e-15);
  }
}

TEST(Units, OverflowIsAnErrorNotAWrap) {
  const JointScale s = make_joint_scale(node(1 << 20, 160, 1, 0));
  std::int32_t c = 42;
  // 2^31 counts is about 80 rad at this scale.
  EXPECT_EQ(position_to_counts(s, 81.0, c), UnitStatus::overflow);
  EXPECT_EQ(position_to_counts(s, -81.0, c), UnitStatus::overflow);
  EXPECT_EQ(c, 42);  // untouched
  EXPECT_EQ(position_to_counts(s, std::nan(""), c), UnitStatus::not_finite);
  EXPECT_EQ(position_to_counts(s, std::numeric_limits<double>::infinity(), c),
            UnitStatus::not_finite);
  EXPECT_EQ(velocity_to_counts(s, 1e6, c), UnitStatus::overflow);
  // The limit itself: INT32_MAX counts converts, one more does not.
  const JointScale unit = make_joint_scale(node(2.0 * std::numbers::pi, 1.0, 1, 0));
  ASSERT_EQ(position_to_counts(unit, 2147483647.0, c), UnitStatus::ok);
  EXPECT_EQ(c, std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(position_to_counts(unit, 2147483648.0, c), UnitStatus::overflow);
  ASSERT_EQ(position_to_counts(unit, -2147483648.0, c), UnitStatus::ok);
  EXPECT_EQ(position_to_counts(unit, -2147483649.0, c), UnitStatus::overflow);
}

TEST(Units, BadScaleIsRejectedAtSetUp) {
  EXPECT_THROW((void)make_joint_scale(node(0, 100, 1, 0)), std::invalid_argument);
  EXPECT_THROW((void)make_joint_scale(node(100, 100, 0, 0)), std::invalid_argument);
}

TEST(Units, ConversionDoesNotAllocate) {
  const JointScale s = make_joint_scale(node(1 << 20, 160, 1, 0));
  kr210::testing::AllocGuard guard;
  std::int64_t sum = 0;
  for (int i = 0; i < 1000; ++i) {
    std::int32_t c = 0;
    (void)position_to_counts(s, 0.001 * i, c);
    sum += c;
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_GT(sum, 0);
}
