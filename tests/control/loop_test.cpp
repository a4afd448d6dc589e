// Deadlines of the fixed-rate loop: keep the phase, skip missed periods, never burst.
#include "kr210/control/loop.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/hal/loopback.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace kr210::control {
namespace {

constexpr std::int64_t kPeriodNs = 1'000'000;

TEST(NextDeadline, OnTimeAdvancesOnePeriod) {
  const NextDeadline n = next_deadline(10 * kPeriodNs, kPeriodNs, 10 * kPeriodNs + 300'000);
  EXPECT_EQ(n.deadline_ns, 11 * kPeriodNs);
  EXPECT_EQ(n.skipped, 0);
  EXPECT_FALSE(n.overrun);
  // Ending exactly on the next deadline is not an overrun.
  EXPECT_FALSE(next_deadline(10 * kPeriodNs, kPeriodNs, 11 * kPeriodNs).overrun);
}

TEST(NextDeadline, OverrunSkipsToTheNextBoundaryInTheFuture) {
  // The cycle at 10 ms ended at 13.4 ms: 11, 12 and 13 ms are gone; the next cycle is at 14 ms.
  const NextDeadline n = next_deadline(10 * kPeriodNs, kPeriodNs, 13 * kPeriodNs + 400'000);
  EXPECT_TRUE(n.overrun);
  EXPECT_EQ(n.skipped, 3);
  EXPECT_EQ(n.deadline_ns, 14 * kPeriodNs);
  EXPECT_GT(n.deadline_ns, 13 * kPeriodNs + 400'000);
  // Just past the next deadline: that one period is skipped.
  const NextDeadline m = next_deadline(10 * kPeriodNs, kPeriodNs, 11 * kPeriodNs + 1);
  EXPECT_EQ(m.skipped, 1);
  EXPECT_EQ(m.deadline_ns, 12 * kPeriodNs);
}

TEST(NextDeadline, KeepsThePhaseOfTheOriginalGrid) {
  const std::int64_t origin = 123'456;
  std::int64_t deadline = origin;
  for (std::int64_t now : {origin + 500, origin + 3 * kPeriodNs + 7, origin + 3 * kPeriodNs + 9}) {
    deadline = next_deadline(deadline, kPeriodNs, now).deadline_ns;
    EXPECT_EQ((deadline - origin) % kPeriodNs, 0);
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

// ---- Realtime mode. These check structure (period kept on average, overruns counted and
// skipped), never a tight time bound: the machine is shared and not PREEMPT_RT.

using namespace std::chrono_literals;

config::ControllerConfig realtime_config(double rate_hz, const std::string& telemetry,
                                         int max_consecutive) {
  config::ControllerConfig c;
  c.backend = "loopback";
  c.rate_hz = rate_hz;
  c.realtime.lock_memory = false;
  c.realtime.fifo_priority = 10;  // best effort; refused is fine
  c.overrun.max_consecutive = max_consecutive;
  c.telemetry.path = ::testing::TempDir() + telemetry;
  return c;
}

struct TimingRig {
  TimingRig(double rate_hz, const std::string& telemetry, int max_consecutive = 1'000'000)
      : config(realtime_config(rate_hz, telemetry, max_consecutive)) {}
  static config::RobotConfig make_robot() {
    config::RobotConfig r;
    r.model = kinematics::kr210_defaults();
    return r;
  }
  void start() {
    controller.configure();
    controller.activate();
    controller.start_realtime();
  }
  // Keeps a PTP running back and forth (a real workload for the cycle).
  void keep_moving(std::chrono::milliseconds duration) {
    const auto until = std::chrono::steady_clock::now() + duration;
    JointVector a = JointVector::Zero();
    JointVector b;
    b << 0.5, 0.3, -0.3, 0.5, 0.4, 0.5;
    while (std::chrono::steady_clock::now() < until) {
      const ControllerStatus s = controller.status();
      if (s.at_rest() && s.last_finished_id == s.motion_id) {
        JointState start;
        start.q = s.q_cmd;
        Trajectory t;
        const JointVector& goal = (s.q_cmd - a).norm() < 1e-6 ? b : a;
        if (plan_ptp(robot.model.limits, start, goal, 1.0, t) == PlanStatus::ok) {
          (void)controller.submit(t);
        }
      }
      std::this_thread::sleep_for(5ms);
    }
  }
  std::vector<std::vector<double>> rows() const {
    std::ifstream in(config.telemetry.path);
    std::string line;
    std::getline(in, line);
    std::vector<std::vector<double>> out;
    while (std::getline(in, line)) {
      std::vector<double> row;
      std::size_t start = 0;
      while (start <= line.size()) {
        const std::size_t comma = std::min(line.find(',', start), line.size());
        row.push_back(std::stod(line.substr(start, comma - start)));
        start = comma + 1;
      }
      out.push_back(std::move(row));
    }
    return out;
  }
  config::RobotConfig robot = make_robot();  // before the controller, which copies the limits
  config::ControllerConfig config;
  hal::LoopbackHardware hw;
  Controller controller{robot, config, hw};
};

constexpr std::size_t kColT = 0, kColOverrun = 51;

TEST(ControllerTiming, RealtimeKeepsThePeriodOnAverageAndRecordsEveryCycle) {
  TimingRig rig(1000.0, "kr210_timing_period.csv");
  rig.start();
  rig.keep_moving(2000ms);
  rig.controller.shutdown();
  const StatsReport stats = rig.controller.statistics();
  EXPECT_GT(stats.cycles, 1000u);
  EXPECT_NEAR(stats.mean_period_us, 1000.0, 10.0) << stats.to_text();
  EXPECT_EQ(stats.telemetry_dropped, 0u);
  EXPECT_FALSE(rig.controller.status().fault.latched())
      << rig.controller.status().fault.message.data();
  const auto rows = rig.rows();
  ASSERT_EQ(rows.size(), stats.cycles);
  // The loop clock is the deadline grid: every step is a whole number of periods, and the periods
  // run plus those skipped account for the whole span.
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double periods = (rows[i][kColT] - rows[i - 1][kColT]) / 1e-3;
    ASSERT_NEAR(periods, std::round(periods), 1e-3) << i;
    ASSERT_GE(std::round(periods), 1.0) << i;
  }
  const double span = (rows.back()[kColT] - rows.front()[kColT]) / 1e-3;
  EXPECT_NEAR(span + 1.0, static_cast<double>(stats.cycles + stats.skipped_periods), 1e-3);
  std::remove(rig.config.telemetry.path.c_str());
}

TEST(ControllerTiming, InjectedOverrunsAreCountedAndSkippedNotCaughtUp) {
  TimingRig rig(500.0, "kr210_timing_overrun.csv");  // 2 ms period
  rig.start();
  std::this_thread::sleep_for(200ms);
  rig.hw.inject_read_delay(5ms);  // every cycle now takes > 2 periods
  std::this_thread::sleep_for(100ms);
  rig.hw.inject_read_delay(0ms);
  std::this_thread::sleep_for(200ms);
  rig.controller.shutdown();
  const StatsReport stats = rig.controller.statistics();
  EXPECT_GE(stats.overruns, 5u) << stats.to_text();
  EXPECT_GE(stats.max_consecutive_overruns, 5u);
  EXPECT_GE(stats.skipped_periods, 2 * 5u);  // 5 ms of work skips at least 2 periods each
  EXPECT_GE(stats.compute.max_us, 5000.0);
  const auto rows = rig.rows();
  ASSERT_EQ(rows.size(), stats.cycles);
  std::uint64_t overrun_rows = 0;
  for (std::size_t i = 0; i + 1 < rows.size(); ++i) {
    if (rows[i][kColOverrun] == 1.0) {
      ++overrun_rows;
      // Not a burst: the cycle after an overrun starts on a later period boundary.
      EXPECT_GE(rows[i + 1][kColT] - rows[i][kColT], 2 * 2e-3 - 1e-9) << i;
    }
  }
  EXPECT_GE(overrun_rows + 1, stats.overruns);
  std::remove(rig.config.telemetry.path.c_str());
}

// A late cycle must not make the command jump: the interpolation clock advances one period per
// cycle that runs, so missed periods delay the motion (the drives see a continuous stream of
// targets) instead of skipping a stretch of it.
TEST(ControllerTiming, MissedPeriodsDelayTheMotionInsteadOfMakingTheCommandJump) {
  constexpr double kPeriod = 2e-3;
  TimingRig rig(1.0 / kPeriod, "kr210_timing_interpolation.csv");
  rig.start();
  JointState start;
  start.q = JointVector::Zero();
  JointVector goal;
  goal << 0.5, 0.3, -0.3, 0.5, 0.4, 0.5;
  Trajectory plan;
  ASSERT_EQ(plan_ptp(rig.robot.model.limits, start, goal, 1.0, plan), PlanStatus::ok);
  ASSERT_GT(plan.duration_s(), 0.4);
  std::this_thread::sleep_for(20ms);
  const SubmitResult submitted = rig.controller.submit(plan);
  ASSERT_TRUE(submitted.ok()) << submitted.error;
  std::this_thread::sleep_for(std::chrono::duration<double>(0.3 * plan.duration_s()));
  rig.hw.inject_read_delay(5ms);  // each cycle now misses at least two periods
  std::this_thread::sleep_for(60ms);
  rig.hw.inject_read_delay(0ms);
  const auto until = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < until) {
    const ControllerStatus s = rig.controller.status();
    if (s.at_rest() && s.last_finished_id == submitted.id) {
      break;
    }
    std::this_thread::sleep_for(5ms);
  }
  rig.controller.shutdown();
  ASSERT_FALSE(rig.controller.status().fault.latched())
      << rig.controller.status().fault.message.data();

  constexpr std::size_t kColCycle = 1, kColQ = 4, kColQd = 10, kColQdd = 16;
  const auto rows = rig.rows();
  const auto moving = [&](std::size_t i) {
    for (int j = 0; j < kNumJoints; ++j) {
      if (rows[i][kColQd + j] != 0.0) {
        return true;
      }
    }
    return false;
  };
  std::size_t first = rows.size();
  std::size_t last = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (moving(i)) {
      first = std::min(first, i);
      last = i;
    }
  }
  ASSERT_LT(first, last);
  std::uint64_t skipped = 0;
  for (std::size_t i = first; i < last; ++i) {
    const double dt = rows[i + 1][kColT] - rows[i][kColT];
    skipped += static_cast<std::uint64_t>(std::llround(dt / kPeriod)) - 1;
    // From one cycle to the next the command moves by at most one period of the plan, however
    // late the second cycle ran (1e-8: the CSV's 9 digits).
    for (int j = 0; j < kNumJoints; ++j) {
      const double step = std::abs(rows[i + 1][kColQ + j] - rows[i][kColQ + j]);
      const double qd = std::max(std::abs(rows[i][kColQd + j]), std::abs(rows[i + 1][kColQd + j]));
      const double qdd =
          std::max(std::abs(rows[i][kColQdd + j]), std::abs(rows[i + 1][kColQdd + j]));
      ASSERT_LE(step, qd * kPeriod + qdd * kPeriod * kPeriod + 1e-8)
          << "row " << i << " joint " << j << ", " << dt / kPeriod << " periods apart";
    }
  }
  EXPECT_GE(skipped, 10u) << "the injected delay fell outside the motion";
  // The motion ran for its planned duration on the interpolation clock (cycles run), and the
  // missed periods made it that much longer on the wall clock.
  const double cycles_run = rows[last][kColCycle] - rows[first][kColCycle];
  EXPECT_NEAR(cycles_run * kPeriod, plan.duration_s(), 2 * kPeriod);
  EXPECT_NEAR(rows[last][kColT] - rows[first][kColT],
              plan.duration_s() + static_cast<double>(skipped) * kPeriod, 2 * kPeriod);
  std::remove(rig.config.telemetry.path.c_str());
}

TEST(ControllerTiming, ConsecutiveOverrunsLatchAFault) {
  TimingRig rig(500.0, "kr210_timing_overrun_fault.csv", 3);
  rig.start();
  std::this_thread::sleep_for(100ms);
  rig.hw.inject_read_delay(5ms);
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (!rig.controller.status().fault.latched() && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(2ms);
  }
  rig.hw.inject_read_delay(0ms);
  const FaultInfo fault = rig.controller.status().fault;
  EXPECT_EQ(fault.reason, FaultReason::overrun) << fault.message.data();
  EXPECT_DOUBLE_EQ(fault.value, 3.0);
  rig.controller.shutdown();
  std::remove(rig.config.telemetry.path.c_str());
}

}  // namespace
}  // namespace kr210::control
