// Deadlines of the fixed-rate loop: keep the phase, skip missed periods, never burst.
#include "kr210/control/loop.hpp"

#include <gtest/gtest.h>

namespace kr210::control {
namespace {

constexpr std::int64_t kPeriod = 1'000'000;

TEST(NextDeadline, OnTimeAdvancesOnePeriod) {
  const NextDeadline n = next_deadline(10 * kPeriod, kPeriod, 10 * kPeriod + 300'000);
  EXPECT_EQ(n.deadline_ns, 11 * kPeriod);
  EXPECT_EQ(n.skipped, 0);
  EXPECT_FALSE(n.overrun);
  // Ending exactly on the next deadline is not an overrun.
  EXPECT_FALSE(next_deadline(10 * kPeriod, kPeriod, 11 * kPeriod).overrun);
}

TEST(NextDeadline, OverrunSkipsToTheNextBoundaryInTheFuture) {
  // The cycle at 10 ms ended at 13.4 ms: 11, 12 and 13 ms are gone; the next cycle is at 14 ms.
  const NextDeadline n = next_deadline(10 * kPeriod, kPeriod, 13 * kPeriod + 400'000);
  EXPECT_TRUE(n.overrun);
  EXPECT_EQ(n.skipped, 3);
  EXPECT_EQ(n.deadline_ns, 14 * kPeriod);
  EXPECT_GT(n.deadline_ns, 13 * kPeriod + 400'000);
  // Just past the next deadline: that one period is skipped.
  const NextDeadline m = next_deadline(10 * kPeriod, kPeriod, 11 * kPeriod + 1);
  EXPECT_EQ(m.skipped, 1);
  EXPECT_EQ(m.deadline_ns, 12 * kPeriod);
}

TEST(NextDeadline, KeepsThePhaseOfTheOriginalGrid) {
  const std::int64_t origin = 123'456;
  std::int64_t deadline = origin;
  for (std::int64_t now : {origin + 500, origin + 3 * kPeriod + 7, origin + 3 * kPeriod + 9}) {
    deadline = next_deadline(deadline, kPeriod, now).deadline_ns;
    EXPECT_EQ((deadline - origin) % kPeriod, 0);
    EXPECT_GT(deadline, now);
  }
}

TEST(MonotonicClock, SleepUntilAnAbsoluteDeadlineDoesNotWakeEarly) {
  const std::int64_t deadline = monotonic_now_ns() + 2'000'000;
  sleep_until_ns(deadline);
  EXPECT_GE(monotonic_now_ns(), deadline);
  sleep_until_ns(deadline - 1'000'000);  // in the past: returns at once
  EXPECT_GE(monotonic_now_ns(), deadline);
}

}  // namespace
}  // namespace kr210::control
