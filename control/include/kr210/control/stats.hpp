#pragma once
/// Loop statistics: wake-up latency and compute time histograms, overrun counters.
///
/// The control thread records into fixed-size log-linear histograms (64 sub-bins per power of two
/// of nanoseconds: every value up to 2^40 ns lands in a bin at most 1.6 % wide, no allocation,
/// relaxed atomics only). Any other thread may take a snapshot at any time; percentiles come from
/// the bins (bin midpoint, clamped to the exact min and max).

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace kr210::control {

class LatencyHistogram {
 public:
  static constexpr int kSubBits = 6;
  static constexpr int kSub = 1 << kSubBits;  // 64
  static constexpr int kMaxShift = 34;        // values up to 2^41 ns
  static constexpr int kBins = 2 * kSub + kMaxShift * kSub;

  LatencyHistogram() noexcept { reset(); }
  LatencyHistogram(const LatencyHistogram&) = delete;
  LatencyHistogram& operator=(const LatencyHistogram&) = delete;

  /// Control thread (single writer). Negative values count as 0.
  void record(std::int64_t value_ns) noexcept;
  /// Not concurrently with record().
  void reset() noexcept;

  /// Bin of a value, and the [lower, upper) range of a bin [ns].
  [[nodiscard]] static int bin_of(std::int64_t value_ns) noexcept;
  [[nodiscard]] static std::int64_t bin_lower(int bin) noexcept;
  [[nodiscard]] static std::int64_t bin_upper(int bin) noexcept;

  [[nodiscard]] std::uint64_t count() const noexcept { return count_.load(kRelaxed); }
  [[nodiscard]] std::int64_t min_ns() const noexcept { return min_.load(kRelaxed); }
  [[nodiscard]] std::int64_t max_ns() const noexcept { return max_.load(kRelaxed); }
  [[nodiscard]] std::uint64_t bin_count(int bin) const noexcept {
    return bins_[bin].load(kRelaxed);
  }
  [[nodiscard]] double mean_ns() const noexcept;
  /// Value at quantile q in [0, 1] [ns]; 0 when empty. Any thread (reads a moving snapshot).
  [[nodiscard]] double quantile_ns(double q) const noexcept;

 private:
  static constexpr auto kRelaxed = std::memory_order_relaxed;
  std::array<std::atomic<std::uint64_t>, kBins> bins_;
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> min_{0};
  std::atomic<std::int64_t> max_{0};
  std::atomic<double> sum_ns_{0.0};
};

/// Percentiles of one histogram, in microseconds.
struct LatencySummary {
  std::uint64_t count = 0;
  double min_us = 0, p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0, mean_us = 0;
};
LatencySummary summarize(const LatencyHistogram& histogram) noexcept;

/// Counts of a fixed linear histogram [0, bin), [bin, 2 bin), ... plus one overflow bin, derived
/// from the log-linear bins (each bin's count goes to the linear bin of its midpoint). Allocates:
/// not for the control thread.
std::vector<std::uint64_t> linear_histogram(const LatencyHistogram& histogram, std::int64_t bin_us,
                                            std::int64_t max_us);

/// Counters and histograms the control loop writes (control thread) and anyone reads.
struct LoopStats {
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> overruns{0};         ///< cycles that ended past the next deadline
  std::atomic<std::uint64_t> skipped_periods{0};  ///< periods dropped, not caught up
  std::atomic<std::uint64_t> max_consecutive_overruns{0};
  std::atomic<std::int64_t> first_wake_ns{0};  ///< loop clock of the first cycle's wake-up
  std::atomic<std::int64_t> last_wake_ns{0};
  LatencyHistogram wakeup;   ///< actual wake-up minus deadline (0 in stepped mode)
  LatencyHistogram compute;  ///< wake-up to end of hw.write
  /// Paced by the backend (hal::HardwareInterface::paced_period): the cycle as the robot sees
  /// it, start of one cycle to the next (its packets' receipt), and receipt to end of hw.write.
  LatencyHistogram interval;
  LatencyHistogram receive_to_send;

  void reset() noexcept;
};

/// A copy of the statistics at one moment, for printing (non-real-time).
struct StatsReport {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  std::uint64_t skipped_periods = 0;
  std::uint64_t max_consecutive_overruns = 0;
  std::uint64_t telemetry_dropped = 0;
  std::uint64_t events_dropped = 0;
  double period_us = 0;       ///< configured
  double mean_period_us = 0;  ///< measured between the first and the last wake-up
  LatencySummary wakeup;
  LatencySummary compute;
  bool paced = false;              ///< the backend clocked the loop (then the two below count)
  LatencySummary interval;         ///< start to start of the backend's cycles
  LatencySummary receive_to_send;  ///< the backend's cycle start to the end of hw.write
  std::int64_t histogram_bin_us = 10;
  std::vector<std::uint64_t> wakeup_histogram;  ///< linear bins, last = overflow
  std::vector<std::uint64_t> compute_histogram;

  /// `{"cycles":N,"overruns":N,"wakeup_latency_us":{"min":..,"p50":..,"p99":..,"p999":..,
  /// "max":..},"compute_us":{...}, ...extra keys}` on one line.
  [[nodiscard]] std::string to_json() const;
  /// A human-readable table with both histograms.
  [[nodiscard]] std::string to_text() const;
};

}  // namespace kr210::control
