// Every stop of `serve` is a controlled stop (issue 25): disable, SIGTERM and SIGHUP during a
// jog at full speed bring the arm to rest on the jerk-limited stop before the drives are disabled
// (the telemetry's last rows at rest, no step in commanded velocity), on the loopback machine and
// the simulator; and one controller per backend: an enable racing a disable never runs a second
// control loop beside the one still stopping (in process, on a counting backend).
#include "kr210/config/controller.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/server/server.hpp"
#include "kr210/server/session_backend.hpp"
#include "serve_process.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace kr210::server::test {
namespace {
namespace serve_stop_test {  // this file's helpers (the tests may build as one unity source)

struct Telemetry {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  [[nodiscard]] std::size_t column(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    return static_cast<std::size_t>(it - header.begin());
  }
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) {
    cells.push_back(cell);
  }
  return cells;
}

Telemetry read_telemetry(const std::string& path) {
  Telemetry t;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) {
    return t;
  }
  t.header = split(line);
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (const std::string& cell : split(line)) {
      row.push_back(std::strtod(cell.c_str(), nullptr));
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

enum class StopBy { disable, sigterm, sighup };

// Jogs joint 1 at 100 % (renewed every 50 ms, inside the 0.2 s dead-man) for 0.8 s, then stops
// the way `how` says while the jog is still at full speed; the telemetry of that enable.
void jog_then_stop(const std::vector<std::string>& backend, StopBy how, const std::string& tag) {
  const std::string telemetry = temp_dir(tag) + "/jog.csv";
  std::vector<std::string> args = backend;
  args.insert(args.end(), {"--telemetry", telemetry});
  Serve serve(tag, args);
  ASSERT_GT(serve.port(), 0) << serve.err();
  ASSERT_EQ(serve.post("/api/v1/enable").status, 200) << serve.err();
  const Json jog = {{"mode", "joint"}, {"axis", 0}, {"speed", 100}};
  const auto end = Clock::now() + 800ms;
  while (Clock::now() < end) {
    const Response r = serve.post("/api/v1/jog", jog);
    ASSERT_EQ(r.status, 200) << r.body;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_EQ(serve.post("/api/v1/jog", jog).status, 200);  // renewed: the jog is at full speed
  switch (how) {
    case StopBy::disable: {
      const Response r = serve.post("/api/v1/disable");
      EXPECT_EQ(r.status, 200) << r.body;
      serve.process().signal(SIGTERM);
      break;
    }
    case StopBy::sigterm:
      serve.process().signal(SIGTERM);
      break;
    case StopBy::sighup:
      serve.process().signal(SIGHUP);
      break;
  }
  EXPECT_EQ(serve.process().wait(60s), 0) << serve.err();

  const Telemetry t = read_telemetry(telemetry);
  ASSERT_GT(t.rows.size(), 100U) << telemetry;
  const std::size_t time = t.column("t_s");
  const std::size_t qd1 = t.column("qd_cmd_1");
  ASSERT_LT(qd1 + 11, t.header.size());
  // It jogged at full speed: 25 % of joint 1's velocity limit (JogLimits).
  const double v_jog = 0.25 * kr210::testing::shipped::robot().model.limits.velocity_rad_s[0];
  double peak = 0.0;
  for (const auto& row : t.rows) {
    peak = std::max(peak, std::abs(row[qd1]));
  }
  EXPECT_GT(peak, 0.95 * v_jog) << "the jog never reached full speed";
  // The last row, written before the drives were disabled: at rest (velocity and acceleration
  // commanded zero on every joint).
  const auto& last = t.rows.back();
  for (std::size_t j = 0; j < 6; ++j) {
    EXPECT_EQ(last[qd1 + j], 0.0) << "qd_cmd_" << j + 1 << " in the last telemetry row";
    EXPECT_EQ(last[qd1 + 6 + j], 0.0) << "qdd_cmd_" << j + 1 << " in the last telemetry row";
  }
  // No step in commanded velocity anywhere: within joint 1's acceleration limit per period.
  const double a_max = kr210::testing::shipped::robot().model.limits.acceleration_rad_s2[0];
  double worst = 0.0;
  for (std::size_t i = 1; i < t.rows.size(); ++i) {
    const double dt = t.rows[i][time] - t.rows[i - 1][time];
    if (dt > 0.0) {
      worst = std::max(worst, std::abs(t.rows[i][qd1] - t.rows[i - 1][qd1]) / dt);
    }
  }
  EXPECT_LE(worst, 1.05 * a_max) << "a step in joint 1's commanded velocity";
  std::printf("[measure] %s: %zu rows, peak %.3f rad/s, worst dv/dt %.2f rad/s^2 (limit %.1f)\n",
              tag.c_str(), t.rows.size(), peak, worst, a_max);
}

const std::vector<std::string> kLoopback = {"--backend", "loopback", "--rate", "250"};
const std::vector<std::string> kSimBackend = {"--backend", "sim", "--rate", "250"};

// The loopback machine, counting the controllers that own it at once (activate..deactivate).
class CountingHardware final : public hal::HardwareInterface {
 public:
  const char* name() const noexcept override { return "counting"; }
  hal::Status configure() override { return inner_.configure(); }
  hal::Status activate() override {
    const int now = ++active_;
    int seen = max_active_.load();
    while (now > seen && !max_active_.compare_exchange_weak(seen, now)) {
    }
    ++activations_;
    hal::Status s = inner_.activate();
    state_ = inner_.state();
    command_ = inner_.command();
    return s;
  }
  hal::Status deactivate() override {
    --active_;
    return inner_.deactivate();
  }
  hal::Status shutdown() override { return inner_.shutdown(); }
  hal::ReturnType read(hal::Duration time, hal::Duration period) noexcept override {
    const hal::ReturnType r = inner_.read(time, period);
    state_ = inner_.state();
    return r;
  }
  hal::ReturnType write(hal::Duration time, hal::Duration period) noexcept override {
    inner_.command() = command_;
    return inner_.write(time, period);
  }
  [[nodiscard]] int max_active() const noexcept { return max_active_.load(); }
  [[nodiscard]] int activations() const noexcept { return activations_.load(); }

 private:
  hal::LoopbackHardware inner_;
  std::atomic<int> active_{0};
  std::atomic<int> max_active_{0};
  std::atomic<int> activations_{0};
};

}  // namespace serve_stop_test
using namespace serve_stop_test;

TEST(ServeStop, DisableDuringAFullSpeedJogStopsBeforeDisablingLoopback) {
  jog_then_stop(kLoopback, StopBy::disable, "jog-disable-loopback");
}
TEST(ServeStop, SigtermDuringAFullSpeedJogStopsBeforeDisablingLoopback) {
  jog_then_stop(kLoopback, StopBy::sigterm, "jog-sigterm-loopback");
}
TEST(ServeStop, SighupDuringAFullSpeedJogStopsBeforeDisablingLoopback) {
  jog_then_stop(kLoopback, StopBy::sighup, "jog-sighup-loopback");
}
TEST(ServeStop, DisableDuringAFullSpeedJogStopsBeforeDisablingSim) {
  jog_then_stop(kSimBackend, StopBy::disable, "jog-disable-sim");
}
TEST(ServeStop, SigtermDuringAFullSpeedJogStopsBeforeDisablingSim) {
  jog_then_stop(kSimBackend, StopBy::sigterm, "jog-sigterm-sim");
}
TEST(ServeStop, SighupDuringAFullSpeedJogStopsBeforeDisablingSim) {
  jog_then_stop(kSimBackend, StopBy::sighup, "jog-sighup-sim");
}

TEST(ServeStop, EnableRacingDisableNeverRunsTwoControllers) {
  const config::RobotConfig& robot = kr210::testing::shipped::robot();
  config::ControllerConfig cfg;
  cfg.backend = "loopback";
  cfg.rate_hz = 500.0;
  cfg.realtime.lock_memory = false;
  cfg.realtime.fifo_priority = 0;
  cfg.realtime.prefault_stack_bytes = 0;
  cfg.overrun.max_consecutive = 1'000'000;
  // The shipped scene: the server's motion check is built from it (an empty one has no shelf).
  const config::SceneConfig& scene = kr210::testing::shipped::scene();
  CountingHardware hw;
  SessionBackend backend(hw);
  ASSERT_TRUE(backend.configure().ok);
  ServerOptions options;
  Server server(robot, cfg, scene, backend, options);  // not started: enable/disable directly
  std::atomic<int> refused{0};
  std::thread enabler([&] {
    for (int i = 0; i < 100; ++i) {
      try {
        server.enable();
      } catch (const std::exception&) {
        ++refused;  // another controller still stopping: refused (HTTP 409), never run beside it
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200 * (i % 7)));
    }
  });
  std::thread disabler([&] {
    for (int i = 0; i < 100; ++i) {
      try {
        server.disable();
      } catch (const std::exception& e) {
        ADD_FAILURE() << "disable: " << e.what();
      }
      std::this_thread::sleep_for(std::chrono::microseconds(150 * (i % 5)));
    }
  });
  enabler.join();
  disabler.join();
  server.disable();
  EXPECT_EQ(hw.max_active(), 1) << hw.activations() << " activations, " << refused.load()
                                << " enables refused";
  EXPECT_GT(hw.activations(), 0);
  EXPECT_FALSE(backend.owned());
  std::printf("[measure] enable racing disable x100: %d activations, %d refused, max %d at once\n",
              hw.activations(), refused.load(), hw.max_active());
}

}  // namespace
}  // namespace kr210::server::test
