// SessionBackend (what serve hands each Controller) forwards the pacing of a backend that clocks
// the loop (hal::HardwareInterface::paced_period / wait_cycle, e.g. rsi); without it serve ran
// such a backend at a fixed rate and latched feedback_stale.
#include "kr210/hal/hardware.hpp"
#include "kr210/server/session_backend.hpp"

#include <gtest/gtest.h>

namespace kr210::server {
namespace {

/// A backend that only paces: the lifecycle succeeds, read/write do nothing.
class PacedFake final : public hal::HardwareInterface {
 public:
  explicit PacedFake(std::int64_t period_ns) : period_ns_(period_ns) {}
  [[nodiscard]] const char* name() const noexcept override { return "paced-fake"; }
  [[nodiscard]] hal::Status configure() override { return hal::Status::success(); }
  [[nodiscard]] hal::Status activate() override { return hal::Status::success(); }
  [[nodiscard]] hal::Status deactivate() override { return hal::Status::success(); }
  [[nodiscard]] hal::Status shutdown() override { return hal::Status::success(); }
  [[nodiscard]] hal::ReturnType read(hal::Duration, hal::Duration) noexcept override {
    return hal::ReturnType::ok;
  }
  [[nodiscard]] hal::ReturnType write(hal::Duration, hal::Duration) noexcept override {
    return hal::ReturnType::ok;
  }
  [[nodiscard]] hal::Duration paced_period() const noexcept override {
    return hal::Duration{period_ns_};
  }
  [[nodiscard]] bool wait_cycle(hal::Duration timeout, std::int64_t& begin_ns) noexcept override {
    if (period_ns_ == 0) {
      return HardwareInterface::wait_cycle(timeout, begin_ns);
    }
    ++waits;
    last_timeout = timeout;
    begin_ns = 1234;
    return true;
  }
  int waits = 0;
  hal::Duration last_timeout{0};

 private:
  std::int64_t period_ns_;
};

TEST(SessionBackendPacing, ForwardsThePacingOfTheInnerBackend) {
  PacedFake inner(4'000'000);
  SessionBackend session(inner);
  EXPECT_EQ(session.paced_period().count(), 4'000'000);
  std::int64_t begin = 0;
  EXPECT_TRUE(session.wait_cycle(hal::Duration{8'000'000}, begin));
  EXPECT_EQ(begin, 1234);
  EXPECT_EQ(inner.waits, 1);
  EXPECT_EQ(inner.last_timeout.count(), 8'000'000);

  PacedFake fixed(0);  // a fixed-rate backend stays fixed-rate through the session
  SessionBackend plain(fixed);
  EXPECT_EQ(plain.paced_period().count(), 0);
  EXPECT_FALSE(plain.wait_cycle(hal::Duration{1}, begin));
}

}  // namespace
}  // namespace kr210::server
