#pragma once
/// Allocation counting for tests (in the spirit of Drake's LimitMalloc).
///
/// Linking kr210::test_support replaces the global operator new/delete with counting versions.
/// While an AllocGuard is alive on a thread, every allocation made by that thread is counted.
///
///   kr210::testing::AllocGuard guard;
///   run_the_cycle();
///   EXPECT_EQ(guard.allocations(), 0);

#include <cstddef>

namespace kr210::testing {

class AllocGuard {
 public:
  AllocGuard() noexcept;
  ~AllocGuard();
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;

  /// Allocations by this thread since the guard was made.
  [[nodiscard]] std::size_t allocations() const noexcept;

 private:
  std::size_t start_;
  bool previous_armed_;
};

/// Allocations counted on this thread while armed, over the thread's life.
std::size_t thread_allocation_count() noexcept;

}  // namespace kr210::testing
