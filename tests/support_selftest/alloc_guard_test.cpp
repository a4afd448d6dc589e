#include "alloc_guard.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

namespace {

TEST(AllocGuard, CountsAllocationsWhileArmed) {
  kr210::testing::AllocGuard guard;
  auto p = std::make_unique<int>(3);
  std::vector<double> v(100);
  EXPECT_EQ(guard.allocations(), 2u);
  EXPECT_EQ(*p + static_cast<int>(v.size()), 103);
}

TEST(AllocGuard, CountsNothingForStackWork) {
  kr210::testing::AllocGuard guard;
  double sum = 0;
  for (int i = 0; i < 100; ++i)
    sum += i;
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(sum, 4950.0);
}

}  // namespace
