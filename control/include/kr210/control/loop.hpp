#pragma once
/// Clock and deadline helpers of the fixed-rate loop (CLOCK_MONOTONIC, absolute deadlines).
///
/// The loop sleeps with clock_nanosleep(TIMER_ABSTIME) until its deadline, runs one cycle, and
/// advances the deadline by one period. When a cycle ends past the next deadline (an overrun), the
/// periods that were missed are skipped, not caught up in a burst: the next deadline is the first
/// period boundary still in the future. All functions are noexcept and allocation free.

#include <cstdint>

namespace kr210::control {

enum class ClockMode : std::uint8_t {
  realtime,  ///< a dedicated thread sleeping to absolute deadlines
  stepped,   ///< no thread, no sleeping: the caller runs cycles back to back, simulated time
};

/// CLOCK_MONOTONIC now [ns].
[[nodiscard]] std::int64_t monotonic_now_ns() noexcept;

/// Sleeps until `deadline_ns` on CLOCK_MONOTONIC (TIMER_ABSTIME, restarted on EINTR).
void sleep_until_ns(std::int64_t deadline_ns) noexcept;

struct NextDeadline {
  std::int64_t deadline_ns = 0;  ///< the next deadline to sleep to
  std::int64_t skipped = 0;      ///< whole periods dropped because they were already past
  bool overrun = false;          ///< the cycle ended after `deadline + period`
};

/// The deadline after `deadline_ns` once a cycle has ended at `now_ns`: deadline + period if that
/// is still ahead, else the first later period boundary after now (skip, never burst).
[[nodiscard]] NextDeadline next_deadline(std::int64_t deadline_ns, std::int64_t period_ns,
                                         std::int64_t now_ns) noexcept;

}  // namespace kr210::control
