#include "kr210/control/stats.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>

namespace kr210::control {

int LatencyHistogram::bin_of(std::int64_t value_ns) noexcept {
  const auto v = static_cast<std::uint64_t>(std::max<std::int64_t>(value_ns, 0));
  if (v < 2 * kSub) {
    return static_cast<int>(v);
  }
  const int exponent = static_cast<int>(std::bit_width(v)) - 1;  // >= kSubBits + 1
  const int shift = std::min(exponent - kSubBits, kMaxShift);
  const auto sub = std::min<std::uint64_t>(v >> shift, 2 * kSub - 1);  // [kSub, 2 kSub)
  return 2 * kSub + (shift - 1) * kSub + static_cast<int>(sub - kSub);
}

std::int64_t LatencyHistogram::bin_lower(int bin) noexcept {
  if (bin < 2 * kSub) {
    return bin;
  }
  const int shift = (bin - 2 * kSub) / kSub + 1;
  const int sub = (bin - 2 * kSub) % kSub + kSub;
  return static_cast<std::int64_t>(sub) << shift;
}

std::int64_t LatencyHistogram::bin_upper(int bin) noexcept {
  if (bin < 2 * kSub) {
    return bin + 1;
  }
  const int shift = (bin - 2 * kSub) / kSub + 1;
  return bin_lower(bin) + (std::int64_t{1} << shift);
}

void LatencyHistogram::record(std::int64_t value_ns) noexcept {
  value_ns = std::max<std::int64_t>(value_ns, 0);
  bins_[bin_of(value_ns)].fetch_add(1, kRelaxed);
  const auto n = count_.load(kRelaxed);
  if (n == 0 || value_ns < min_.load(kRelaxed)) {
    min_.store(value_ns, kRelaxed);
  }
  if (n == 0 || value_ns > max_.load(kRelaxed)) {
    max_.store(value_ns, kRelaxed);
  }
  sum_ns_.store(sum_ns_.load(kRelaxed) + static_cast<double>(value_ns), kRelaxed);
  count_.store(n + 1, kRelaxed);
}

void LatencyHistogram::reset() noexcept {
  for (auto& bin : bins_) {
    bin.store(0, kRelaxed);
  }
  count_.store(0, kRelaxed);
  min_.store(0, kRelaxed);
  max_.store(0, kRelaxed);
  sum_ns_.store(0.0, kRelaxed);
}

double LatencyHistogram::mean_ns() const noexcept {
  const auto n = count();
  return n == 0 ? 0.0 : sum_ns_.load(kRelaxed) / static_cast<double>(n);
}

double LatencyHistogram::quantile_ns(double q) const noexcept {
  // Sum the bins rather than trusting count_: the writer may be between the two updates.
  std::uint64_t total = 0;
  for (const auto& bin : bins_) {
    total += bin.load(kRelaxed);
  }
  if (total == 0) {
    return 0.0;
  }
  const auto rank = static_cast<std::uint64_t>(
      std::max(1.0, std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(total))));
  std::uint64_t seen = 0;
  for (int i = 0; i < kBins; ++i) {
    seen += bins_[i].load(kRelaxed);
    if (seen >= rank) {
      const double mid = 0.5 * static_cast<double>(bin_lower(i) + bin_upper(i) - 1);
      return std::clamp(mid, static_cast<double>(min_ns()), static_cast<double>(max_ns()));
    }
  }
  return static_cast<double>(max_ns());
}

LatencySummary summarize(const LatencyHistogram& h) noexcept {
  LatencySummary s;
  s.count = h.count();
  if (s.count == 0) {
    return s;
  }
  s.min_us = static_cast<double>(h.min_ns()) * 1e-3;
  s.p50_us = h.quantile_ns(0.50) * 1e-3;
  s.p99_us = h.quantile_ns(0.99) * 1e-3;
  s.p999_us = h.quantile_ns(0.999) * 1e-3;
  s.max_us = static_cast<double>(h.max_ns()) * 1e-3;
  s.mean_us = h.mean_ns() * 1e-3;
  return s;
}

std::vector<std::uint64_t> linear_histogram(const LatencyHistogram& h, std::int64_t bin_us,
                                            std::int64_t max_us) {
  bin_us = std::max<std::int64_t>(bin_us, 1);
  const auto bins = static_cast<std::size_t>((std::max(max_us, bin_us) + bin_us - 1) / bin_us);
  std::vector<std::uint64_t> out(bins + 1, 0);
  for (int i = 0; i < LatencyHistogram::kBins; ++i) {
    const auto n = h.bin_count(i);
    if (n == 0) {
      continue;
    }
    const double mid_us = 0.5e-3 * static_cast<double>(LatencyHistogram::bin_lower(i) +
                                                       LatencyHistogram::bin_upper(i));
    const auto index = static_cast<std::size_t>(mid_us / static_cast<double>(bin_us));
    out[std::min(index, bins)] += n;
  }
  return out;
}

void LoopStats::reset() noexcept {
  cycles.store(0);
  overruns.store(0);
  skipped_periods.store(0);
  max_consecutive_overruns.store(0);
  first_wake_ns.store(0);
  last_wake_ns.store(0);
  wakeup.reset();
  compute.reset();
  interval.reset();
  receive_to_send.reset();
}

namespace {
std::string summary_json(const LatencySummary& s) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer,
                "{\"min\":%.3f,\"p50\":%.3f,\"p99\":%.3f,\"p999\":%.3f,\"max\":%.3f,\"mean\":%.3f}",
                s.min_us, s.p50_us, s.p99_us, s.p999_us, s.max_us, s.mean_us);
  return buffer;
}
std::string summary_row(const char* name, const LatencySummary& s) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, "  %-18s %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f\n", name,
                s.min_us, s.p50_us, s.p99_us, s.p999_us, s.max_us, s.mean_us);
  return buffer;
}
}  // namespace

std::string StatsReport::to_json() const {
  char head[512];
  std::snprintf(head, sizeof head, "{\"cycles\":%llu,\"overruns\":%llu,",
                static_cast<unsigned long long>(cycles), static_cast<unsigned long long>(overruns));
  char tail[512];
  std::snprintf(tail, sizeof tail,
                ",\"skipped_periods\":%llu,\"max_consecutive_overruns\":%llu,"
                "\"telemetry_dropped\":%llu,\"events_dropped\":%llu,\"period_us\":%.3f,"
                "\"mean_period_us\":%.3f}",
                static_cast<unsigned long long>(skipped_periods),
                static_cast<unsigned long long>(max_consecutive_overruns),
                static_cast<unsigned long long>(telemetry_dropped),
                static_cast<unsigned long long>(events_dropped), period_us, mean_period_us);
  std::string paced_json;
  if (paced) {
    paced_json = ",\"paced\":true,\"interval_us\":" + summary_json(interval) +
                 ",\"receive_to_send_us\":" + summary_json(receive_to_send);
  }
  return std::string(head) + "\"wakeup_latency_us\":" + summary_json(wakeup) +
         ",\"compute_us\":" + summary_json(compute) + paced_json + tail;
}

std::string StatsReport::to_text() const {
  char head[512];
  std::snprintf(head, sizeof head,
                "cycles %llu, overruns %llu (max %llu in a row), skipped periods %llu, "
                "telemetry dropped %llu\nperiod %.1f us configured, %.3f us measured mean\n",
                static_cast<unsigned long long>(cycles), static_cast<unsigned long long>(overruns),
                static_cast<unsigned long long>(max_consecutive_overruns),
                static_cast<unsigned long long>(skipped_periods),
                static_cast<unsigned long long>(telemetry_dropped), period_us, mean_period_us);
  std::string out = head;
  out += "  [us]                     min       p50       p99     p99.9       max      mean\n";
  out += summary_row("wake-up latency", wakeup);
  out += summary_row("compute", compute);
  if (paced) {
    out += summary_row("cycle interval", interval);
    out += summary_row("receive to send", receive_to_send);
  }
  out += "  histogram [us]      wake-up    compute\n";
  const std::size_t bins = std::max(wakeup_histogram.size(), compute_histogram.size());
  for (std::size_t i = 0; i < bins; ++i) {
    const auto w = i < wakeup_histogram.size() ? wakeup_histogram[i] : 0;
    const auto c = i < compute_histogram.size() ? compute_histogram[i] : 0;
    if (w == 0 && c == 0) {
      continue;
    }
    char row[128];
    if (i + 1 == bins) {
      std::snprintf(row, sizeof row, "  >= %-8lld %10llu %10llu\n",
                    static_cast<long long>(static_cast<std::int64_t>(i) * histogram_bin_us),
                    static_cast<unsigned long long>(w), static_cast<unsigned long long>(c));
    } else {
      std::snprintf(row, sizeof row, "  %-5lld..%-5lld %10llu %10llu\n",
                    static_cast<long long>(static_cast<std::int64_t>(i) * histogram_bin_us),
                    static_cast<long long>(static_cast<std::int64_t>(i + 1) * histogram_bin_us),
                    static_cast<unsigned long long>(w), static_cast<unsigned long long>(c));
    }
    out += row;
  }
  return out;
}

}  // namespace kr210::control
