// SIGINT mid-motion: a controlled stop, then deactivate, exit status 0, and a telemetry file with
// exactly one row per cycle. The controller runs in a forked child (realtime clock, loopback)
// exactly as `kr210ctl run` does; the parent sends the signal.
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kr210/hal/loopback.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace kr210::control {
namespace {

struct ChildReport {
  std::uint64_t cycles = 0;
  std::uint64_t rows = 0;
  int signal = 0;
  int motion_finished = 0;  // 1 if the PTP reached its target (it must not have)
  int at_rest = 0;
  int active_after = 1;  // backend still active after shutdown (must be 0)
};

// The child: what a controller main does. Never returns.
[[noreturn]] void child_main(int ready_fd, int report_fd, const std::string& telemetry) {
  install_stop_signal_handlers();
  config::RobotConfig robot;
  robot.model = kinematics::kr210_defaults();
  config::ControllerConfig cfg;
  cfg.backend = "loopback";
  cfg.rate_hz = 1000.0;
  cfg.realtime.lock_memory = false;
  cfg.realtime.fifo_priority = 0;
  cfg.overrun.max_consecutive = 1'000'000;
  cfg.telemetry.path = telemetry;
  hal::LoopbackHardware hw;
  Controller controller(robot, cfg, hw);
  controller.configure();
  controller.activate();
  controller.start_realtime();
  JointVector goal;
  goal << 1.5, 0.5, -0.8, 2.0, -1.0, 3.0;
  JointState start;
  Trajectory move;
  if (plan_ptp(robot.model.limits, start, goal, 0.3, move) != PlanStatus::ok) {
    _exit(3);
  }
  const SubmitResult id = controller.submit(move);
  if (!id.ok()) {
    _exit(4);
  }
  const char ready = 'r';
  if (write(ready_fd, &ready, 1) != 1) {
    _exit(5);
  }
  while (stop_signal_received() == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  controller.shutdown();
  ChildReport report;
  const ControllerStatus s = controller.status();
  report.cycles = controller.statistics().cycles;
  report.rows = controller.telemetry_rows_written();
  report.signal = stop_signal_received();
  report.motion_finished = (s.q_cmd - goal).cwiseAbs().maxCoeff() < 1e-6 ? 1 : 0;
  report.at_rest = s.at_rest() && s.qd_cmd.isZero(0.0) ? 1 : 0;
  report.active_after = hw.active() ? 1 : 0;
  if (write(report_fd, &report, sizeof report) != static_cast<ssize_t>(sizeof report)) {
    _exit(6);
  }
  _exit(0);
}

TEST(SignalStop, SigintMidMotionStopsDeactivatesAndKeepsEveryTelemetryRow) {
  const std::string telemetry = ::testing::TempDir() + "kr210_sigint.csv";
  int ready[2];
  int report_pipe[2];
  ASSERT_EQ(pipe(ready), 0);
  ASSERT_EQ(pipe(report_pipe), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(ready[0]);
    close(report_pipe[0]);
    child_main(ready[1], report_pipe[1], telemetry);
  }
  close(ready[1]);
  close(report_pipe[1]);
  char byte = 0;
  ASSERT_EQ(read(ready[0], &byte, 1), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // well inside the ~4 s move
  ASSERT_EQ(kill(child, SIGINT), 0);
  ChildReport report;
  const ssize_t n = read(report_pipe[0], &report, sizeof report);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << "child killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  ASSERT_EQ(n, static_cast<ssize_t>(sizeof report));
  EXPECT_EQ(report.signal, SIGINT);
  EXPECT_EQ(report.motion_finished, 0);
  EXPECT_EQ(report.at_rest, 1);
  EXPECT_EQ(report.active_after, 0);
  EXPECT_GT(report.cycles, 50u);  // it ran (how many depends on the machine load)
  EXPECT_EQ(report.rows, report.cycles);

  // The file itself: one row per cycle, the stop recorded, at rest at the end.
  std::ifstream in(telemetry);
  std::string line;
  std::getline(in, line);
  std::uint64_t rows = 0;
  std::uint64_t stopping_rows = 0;
  std::string last;
  while (std::getline(in, line)) {
    ++rows;
    // phase,safety are the 3rd and 4th columns.
    const auto c1 = line.find(',');
    const auto c2 = line.find(',', c1 + 1);
    const auto c3 = line.find(',', c2 + 1);
    const auto c4 = line.find(',', c3 + 1);
    if (line.substr(c2 + 1, c3 - c2 - 1) == "11" && line.substr(c3 + 1, c4 - c3 - 1) == "1") {
      ++stopping_rows;
    }
    last = line;
  }
  EXPECT_EQ(rows, report.cycles);
  EXPECT_GT(stopping_rows, 0u);
  // The last row: the qd_cmd columns (11th..16th) are all zero.
  std::vector<std::string> cells;
  std::size_t start = 0;
  while (start <= last.size()) {
    const std::size_t comma = std::min(last.find(',', start), last.size());
    cells.push_back(last.substr(start, comma - start));
    start = comma + 1;
  }
  ASSERT_EQ(cells.size(), 52u);
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(std::stod(cells[10 + static_cast<std::size_t>(j)]), 0.0) << j;
  }
  std::remove(telemetry.c_str());
}

}  // namespace
}  // namespace kr210::control
