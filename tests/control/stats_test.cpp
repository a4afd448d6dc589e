// Latency histograms and the statistics report.
#include "kr210/control/stats.hpp"
#include "alloc_guard.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace kr210::control {
namespace {

TEST(LatencyHistogram, BinsAreContiguousAndAtMost1_6PercentWide) {
  for (int bin = 0; bin + 1 < LatencyHistogram::kBins; ++bin) {
    ASSERT_EQ(LatencyHistogram::bin_upper(bin), LatencyHistogram::bin_lower(bin + 1)) << bin;
    const auto lower = LatencyHistogram::bin_lower(bin);
    const auto width = LatencyHistogram::bin_upper(bin) - lower;
    if (lower >= 128) {
      ASSERT_LE(static_cast<double>(width) / static_cast<double>(lower), 1.0 / 64 + 1e-12);
    } else {
      ASSERT_EQ(width, 1);
    }
  }
  std::mt19937_64 rng(11);
  for (int n = 0; n < 100000; ++n) {
    const auto v = static_cast<std::int64_t>(rng() % (std::int64_t{1} << 40));
    const int bin = LatencyHistogram::bin_of(v);
    ASSERT_GE(v, LatencyHistogram::bin_lower(bin));
    ASSERT_LT(v, LatencyHistogram::bin_upper(bin));
  }
  EXPECT_EQ(LatencyHistogram::bin_of(-5), 0);
}

TEST(LatencyHistogram, QuantilesMatchTheExactOnesWithinTheBinWidth) {
  LatencyHistogram h;
  std::mt19937_64 rng(2024);
  std::lognormal_distribution<double> dist(std::log(30'000.0), 0.8);  // ~30 us, long tail
  std::vector<std::int64_t> values;
  for (int i = 0; i < 200000; ++i) {
    values.push_back(static_cast<std::int64_t>(dist(rng)));
    h.record(values.back());
  }
  std::sort(values.begin(), values.end());
  const auto exact = [&](double q) {
    return static_cast<double>(values[static_cast<std::size_t>(std::ceil(q * values.size())) - 1]);
  };
  for (double q : {0.5, 0.9, 0.99, 0.999}) {
    EXPECT_NEAR(h.quantile_ns(q), exact(q), exact(q) * 0.016) << q;
  }
  EXPECT_EQ(h.min_ns(), values.front());
  EXPECT_EQ(h.max_ns(), values.back());
  EXPECT_EQ(h.count(), values.size());
  const LatencySummary s = summarize(h);
  EXPECT_NEAR(s.p99_us, exact(0.99) * 1e-3, exact(0.99) * 0.016e-3);
  EXPECT_DOUBLE_EQ(s.max_us, static_cast<double>(values.back()) * 1e-3);
}

TEST(LatencyHistogram, RecordAllocatesNothing) {
  LatencyHistogram h;
  testing::AllocGuard guard;
  for (int i = 0; i < 100000; ++i) {
    h.record(i * 37);
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

TEST(LatencyHistogram, LinearHistogramKeepsEveryCount) {
  LatencyHistogram h;
  for (int i = 0; i < 1000; ++i) {
    h.record(i * 5'000);  // 0 .. 4995 us
  }
  const auto bins = linear_histogram(h, 100, 2000);  // 20 bins + overflow
  ASSERT_EQ(bins.size(), 21u);
  std::uint64_t total = 0;
  for (auto n : bins) {
    total += n;
  }
  EXPECT_EQ(total, 1000u);
  EXPECT_NEAR(static_cast<double>(bins[0]), 20.0, 1.0);       // 0..100 us: 20 samples
  EXPECT_NEAR(static_cast<double>(bins.back()), 600.0, 2.0);  // >= 2000 us
}

TEST(StatsReport, JsonHasTheContractKeys) {
  StatsReport r;
  r.cycles = 1234;
  r.overruns = 2;
  r.wakeup.p99_us = 12.5;
  const std::string json = r.to_json();
  EXPECT_EQ(json.rfind("{\"cycles\":1234,\"overruns\":2,\"wakeup_latency_us\":{\"min\":", 0), 0u)
      << json;
  for (const char* key :
       {"\"p50\":", "\"p99\":12.500", "\"p999\":", "\"max\":", "\"compute_us\":{"}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_EQ(json.back(), '}');
}

}  // namespace
}  // namespace kr210::control
