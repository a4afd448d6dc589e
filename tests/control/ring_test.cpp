// The lock-free SPSC ring and the triple buffer that carry data across the control thread.
#include "alloc_guard.hpp"
#include "kr210/control/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <stdexcept>
#include <thread>

namespace kr210::control {
namespace {

TEST(SpscRing, RejectsCapacitiesThatAreNotPowersOfTwo) {
  EXPECT_THROW(SpscRing<int>(0), std::invalid_argument);
  EXPECT_THROW(SpscRing<int>(3), std::invalid_argument);
  EXPECT_THROW(SpscRing<int>(1000), std::invalid_argument);
  EXPECT_NO_THROW(SpscRing<int>(1024));
}

TEST(SpscRing, FifoOrderFullAndEmpty) {
  SpscRing<int> ring(4);
  int out = -1;
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_EQ(out, -1);
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(ring.try_push(i));
  }
  EXPECT_FALSE(ring.try_push(99));  // full: refused, not overwritten
  EXPECT_EQ(ring.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.try_pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_TRUE(ring.empty());
  // Wrap around many times.
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(ring.try_push(i));
    ASSERT_TRUE(ring.try_pop(out));
    ASSERT_EQ(out, i);
  }
}

TEST(SpscRing, PushAndPopAllocateNothing) {
  SpscRing<std::uint64_t> ring(256);
  testing::AllocGuard guard;
  std::uint64_t out = 0;
  for (std::uint64_t i = 0; i < 10000; ++i) {
    (void)ring.try_push(i);
    (void)ring.try_pop(out);
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

// One producer thread, one consumer thread: every value arrives once, in order.
TEST(SpscRing, TwoThreadsLoseNothingAndKeepOrder) {
  constexpr std::uint64_t kCount = 2'000'000;
  SpscRing<std::uint64_t> ring(1024);
  std::thread producer([&] {
    std::mt19937_64 rng(7);
    for (std::uint64_t i = 0; i < kCount;) {
      if (ring.try_push(i)) {
        ++i;
      } else if (rng() % 4 == 0) {
        std::this_thread::yield();
      }
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t value = 0;
  std::uint64_t mismatches = 0;
  while (expected < kCount) {
    if (ring.try_pop(value)) {
      mismatches += value != expected ? 1 : 0;
      ++expected;
    }
  }
  producer.join();
  EXPECT_EQ(mismatches, 0u);
  EXPECT_TRUE(ring.empty());
}

struct Pair {
  std::uint64_t a = 0;
  std::uint64_t b = 0;  // always a * 3: a torn read would break it
};

TEST(TripleBuffer, ReaderSeesTheNewestWholeValue) {
  TripleBuffer<Pair> buffer;
  Pair out;
  EXPECT_FALSE(buffer.read(out));
  buffer.publish({1, 3});
  buffer.publish({2, 6});
  EXPECT_TRUE(buffer.read(out));
  EXPECT_EQ(out.a, 2u);
  EXPECT_FALSE(buffer.read(out));  // nothing new: the same value again
  EXPECT_EQ(out.a, 2u);

  constexpr std::uint64_t kCount = 1'000'000;
  std::thread writer([&] {
    for (std::uint64_t i = 3; i <= kCount; ++i) {
      buffer.publish({i, 3 * i});
    }
  });
  std::uint64_t torn = 0;
  std::uint64_t backwards = 0;
  std::uint64_t last = 0;
  while (last < kCount) {
    buffer.read(out);
    torn += out.b != 3 * out.a ? 1 : 0;
    backwards += out.a < last ? 1 : 0;
    last = out.a;
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
}

}  // namespace
}  // namespace kr210::control
