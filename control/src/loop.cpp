#include "kr210/control/loop.hpp"

#include <cerrno>
#include <ctime>

namespace kr210::control {

std::int64_t monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

NextDeadline next_deadline(std::int64_t deadline_ns, std::int64_t period_ns,
                           std::int64_t now_ns) noexcept {
  NextDeadline next;
  next.deadline_ns = deadline_ns + period_ns;
  if (now_ns > next.deadline_ns) {
    next.overrun = true;
    // Skip to the first period boundary after now, keeping the original phase.
    const std::int64_t late = now_ns - next.deadline_ns;
    next.skipped = late / period_ns + 1;
    next.deadline_ns += next.skipped * period_ns;
  }
  return next;
}

}  // namespace kr210::control
