// Fail safe, end to end on a real vcan0 (tools/vcan-tests runs these in the qemu guest): the real
// kr210-drives and kr210ctl executables as processes, and a raw socket in this test that records
// every frame on the bus with its kernel time stamp. Each test makes one thing go wrong (a drive
// refusing to enable, a corrupted set-up, a drive fault before and during motion, the drives
// killed, the controller interrupted, terminated, killed or crashing) and checks on the recorded
// bus that every drive ends disabled or quick-stopped within a stated bound, and that kr210ctl
// names the real cause with exit status 1.
//
// Bounds are loose on time (the software-emulated guest stalls for 100+ ms at times) and never
// loose on the end state. Measured figures are printed with "[bound]".
#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/cia402.hpp"
#include "kr210/can_backend/socketcan.hpp"

#include <gtest/gtest.h>
#include "child_process.hpp"
#include "vcan.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace kr210::can_backend {
namespace {

using kr210::can_backend::test::vcan_name;

using kr210::testing::ChildProcess;
using kr210::testing::slurp;

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kNodes = 6;

std::string source(const std::string& relative) {
  return std::string(KR210_SOURCE_DIR) + "/" + relative;
}

/// Every frame on the bus from construction on, with the kernel's receive time.
class BusRecorder {
 public:
  struct Record {
    std::chrono::nanoseconds t;  // CLOCK_REALTIME stamp
    Frame frame;
  };

  BusRecorder() {
    SocketCanOptions o;
    o.interface = vcan_name();
    o.fd = true;
    o.receive_buffer_bytes = 4 << 20;
    auto opened = SocketCan::open(o);
    if (!opened) {
      throw std::runtime_error(opened.error);
    }
    bus_ = std::make_unique<SocketCan>(std::move(*opened.socket));
    thread_ = std::thread([this] { run(); });
  }
  ~BusRecorder() {
    stop_ = true;
    thread_.join();
  }
  BusRecorder(const BusRecorder&) = delete;
  BusRecorder& operator=(const BusRecorder&) = delete;

  std::vector<Record> snapshot() const {
    std::lock_guard lock(mutex_);
    return records_;
  }
  std::uint64_t dropped() const { return bus_->counters().dropped; }

  /// Waits until `pred(records)` holds or `timeout` passes.
  template <typename Pred>
  bool wait_for(Pred&& pred, std::chrono::milliseconds timeout) const {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      if (pred(snapshot())) {
        return true;
      }
      std::this_thread::sleep_for(20ms);
    }
    return pred(snapshot());
  }

 private:
  void run() {
    while (!stop_) {
      (void)bus_->wait_readable(5ms);
      Frame f;
      std::chrono::nanoseconds stamp{};
      for (RxResult r = bus_->receive(f, stamp); r != RxResult::none; r = bus_->receive(f, stamp)) {
        if (r == RxResult::frame) {
          std::lock_guard lock(mutex_);
          records_.push_back({stamp, f});
        }
      }
    }
  }

  std::unique_ptr<SocketCan> bus_;
  mutable std::mutex mutex_;
  std::vector<Record> records_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

using Records = std::vector<BusRecorder::Record>;

std::uint16_t u16(const Frame& f) {
  return static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
}
bool is_rpdo1(const Frame& f, int node) {
  return f.id == static_cast<std::uint32_t>(0x200 + node) && f.len >= 2;
}
bool is_tpdo1(const Frame& f, int node) {
  return f.id == static_cast<std::uint32_t>(0x180 + node) && f.len >= 2;
}
bool is_emcy(const Frame& f, int node, std::uint16_t code) {
  return f.id == static_cast<std::uint32_t>(0x80 + node) && f.len == 8 && u16(f) == code;
}

/// The last controlword the master sent to `node`, if any.
std::optional<std::uint16_t> last_controlword(const Records& r, int node) {
  for (auto it = r.rbegin(); it != r.rend(); ++it) {
    if (is_rpdo1(it->frame, node)) {
      return u16(it->frame);
    }
  }
  return std::nullopt;
}

/// The last state `node` reported in its TPDO1 statusword.
std::optional<cia402::State> last_state(const Records& r, int node) {
  for (auto it = r.rbegin(); it != r.rend(); ++it) {
    if (is_tpdo1(it->frame, node)) {
      return cia402::decode_statusword(u16(it->frame));
    }
  }
  return std::nullopt;
}

/// Time of the first record at or after `from` where `pred(frame)` holds.
template <typename Pred>
std::optional<std::chrono::nanoseconds> first_time(const Records& r, Pred&& pred,
                                                   std::chrono::nanoseconds from = {}) {
  for (const auto& rec : r) {
    if (rec.t >= from && pred(rec.frame)) {
      return rec.t;
    }
  }
  return std::nullopt;
}

/// When every node reported a stopped state (TPDO1 not Operation enabled) after `from`: the latest
/// of the nodes' first such reports.
std::optional<std::chrono::nanoseconds> all_stopped_at(const Records& r,
                                                       std::chrono::nanoseconds from) {
  std::chrono::nanoseconds latest{0};
  for (int node = 1; node <= kNodes; ++node) {
    const auto t = first_time(
        r,
        [node](const Frame& f) {
          return is_tpdo1(f, node) &&
                 cia402::decode_statusword(u16(f)) != cia402::State::operation_enabled;
        },
        from);
    if (!t) {
      return std::nullopt;
    }
    latest = std::max(latest, *t);
  }
  return latest;
}

bool every_node_enabled_once(const Records& r) {
  for (int node = 1; node <= kNodes; ++node) {
    if (!first_time(r, [node](const Frame& f) {
          return is_tpdo1(f, node) &&
                 cia402::decode_statusword(u16(f)) == cia402::State::operation_enabled;
        })) {
      return false;
    }
  }
  return true;
}

double ms(std::chrono::nanoseconds d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

std::chrono::nanoseconds realtime_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return std::chrono::seconds(ts.tv_sec) + std::chrono::nanoseconds(ts.tv_nsec);
}

class FailSafeVcan : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(KR210_DRIVES_EXE).empty()) {
      GTEST_SKIP() << "kr210-drives is not built (KR210_BUILD_EMULATOR_TOOL=OFF)";
    }
    const char* tmp = std::getenv("TMPDIR");
    dir_ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/kr210-failsafe-" +
           std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    ::mkdir(dir_.c_str(), 0755);
    recorder_ = std::make_unique<BusRecorder>();
  }

  /// Starts the six drives with the guest's bus settings and extra options.
  void start_drives(std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {KR210_DRIVES_EXE, "--interface", vcan_name(), "--config",
                                     bus_config()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    drives_ = std::make_unique<ChildProcess>(argv, dir_ + "/drives.out", dir_ + "/drives.err");
    // The drives announce themselves with a boot-up heartbeat each.
    ASSERT_TRUE(recorder_->wait_for(
        [](const Records& r) {
          for (int node = 1; node <= kNodes; ++node) {
            if (!first_time(r, [node](const Frame& f) {
                  return f.id == static_cast<std::uint32_t>(0x700 + node);
                })) {
              return false;
            }
          }
          return true;
        },
        10s))
        << "the drives did not start: " << slurp(dir_ + "/drives.err");
  }

  /// Ends the drives (SIGTERM) and returns each node's final CiA 402 state from their summary.
  std::map<int, std::string> stop_drives() {
    std::map<int, std::string> states;
    if (!drives_) {
      return states;
    }
    drives_->signal(SIGTERM);
    (void)drives_->wait(10s);
    std::istringstream lines(drives_->err());
    std::string line;
    while (std::getline(lines, line)) {
      int node = 0;
      char state[64] = {};
      if (std::sscanf(line.c_str(), "node %d: %63[^,],", &node, state) == 2) {
        states[node] = state;
      }
    }
    return states;
  }

  std::unique_ptr<ChildProcess> start_ctl(const std::vector<std::string>& args,
                                          const std::vector<std::string>& env = {}) {
    std::vector<std::string> argv = {KR210_CTL_EXE};
    argv.insert(argv.end(), args.begin(), args.end());
    // A crash requested of an earlier child (KR210_TEST_CRASH) is never inherited.
    return std::make_unique<ChildProcess>(argv, dir_ + "/ctl.out", dir_ + "/ctl.err", env,
                                          std::vector<std::string>{"KR210_TEST_CRASH="});
  }

  std::vector<std::string> run_args(const std::string& repeat = "0") const {
    // Joints in degrees with --deg, speed in percent (kr210ctl's one unit convention).
    return {"run",          "--backend",  "can",      "--controller", controller_config(),
            "--can-config", bus_config(), "--deg",    "--joints",     "20",
            "10",           "-10",        "30",       "20",           "40",
            "--speed",      "20",         "--repeat", repeat};
  }

  std::vector<std::string> pick_place_args() const {
    return {"pick-place",
            "--backend",
            "can",
            "--clock",
            "realtime",
            "--target",
            "1",
            "--speed",
            "20",
            "--controller",
            controller_config(),
            "--can-config",
            bus_config(),
            "--telemetry",
            dir_ + "/pick.csv"};
  }

  /// Waits until every drive reported Operation enabled on the bus.
  void wait_enabled() {
    ASSERT_TRUE(recorder_->wait_for(every_node_enabled_once, 60s))
        << "the drives were never all enabled; kr210ctl said:\n"
        << slurp(dir_ + "/ctl.err");
  }

  /// Every node ended disabled (or quick-stopped) by the drives' own account.
  void expect_every_drive_stopped(const std::map<int, std::string>& states) {
    ASSERT_EQ(states.size(), static_cast<std::size_t>(kNodes)) << drives_->err();
    for (const auto& [node, state] : states) {
      EXPECT_TRUE(state == "switch on disabled" || state == "quick stop active" || state == "fault")
          << "node " << node << " ended in '" << state << "'";
    }
  }

  static std::string bus_config() { return source("tools/vm/can-vcan.yaml"); }
  static std::string controller_config() { return source("tools/vm/controller-vcan.yaml"); }

  std::string dir_;
  std::unique_ptr<BusRecorder> recorder_;
  std::unique_ptr<ChildProcess> drives_;
};

// Node 4 refuses to enable: the drives that did enable get disable voltage, the run says why and
// exits 1 (was: exit 2 with nodes 1-3, 5, 6 left in Operation enabled).
TEST_F(FailSafeVcan, RefusedEnableDisablesEveryDriveAndExits1) {
  start_drives({"--refuse-enable", "4"});
  auto ctl = start_ctl(run_args("1"));
  const auto status = ctl->wait(120s);
  ASSERT_TRUE(status.has_value()) << "kr210ctl did not end";
  EXPECT_EQ(*status, 1) << ctl->err();
  EXPECT_NE(ctl->err().find("node 4 (joint A4) refuses to enable"), std::string::npos)
      << ctl->err();
  std::this_thread::sleep_for(200ms);
  const Records r = recorder_->snapshot();
  for (int node = 1; node <= kNodes; ++node) {
    EXPECT_EQ(last_controlword(r, node).value_or(0xFFFF), cia402::cw::kDisableVoltage)
        << "node " << node;
  }
  expect_every_drive_stopped(stop_drives());
}

// SDO answers corrupted during set-up: bounded retries (sdo_attempts) bring the bus up through
// 1 % corruption; at 40 % they run out, and the run says which request, exit 1 (was: exit 2 on
// the first bad answer).
TEST_F(FailSafeVcan, SdoCorruptionIsRetriedAndExhaustionExits1) {
  start_drives({"--corrupt", "0.4", "--seed", "7"});
  auto ctl = start_ctl(run_args("1"));
  const auto status = ctl->wait(120s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 1) << ctl->err();
  EXPECT_NE(ctl->err().find("attempts"), std::string::npos) << ctl->err();
  expect_every_drive_stopped(stop_drives());
}

// A drive in fault before start-up (EMCY 0x2310): not reset (fault_reset_at_startup: false), the
// run names the node and the code and exits 1 (was: reset silently, exit 0).
TEST_F(FailSafeVcan, DriveFaultBeforeMotionIsReportedWithItsCode) {
  start_drives({"--fault", "2@0"});
  auto ctl = start_ctl(run_args("1"));
  const auto status = ctl->wait(120s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 1) << ctl->err();
  const std::string err = ctl->err();
  EXPECT_NE(err.find("node 2 (joint A2) is in fault at start-up"), std::string::npos) << err;
  EXPECT_NE(err.find("0x2310"), std::string::npos) << err;
  std::this_thread::sleep_for(200ms);
  const Records r = recorder_->snapshot();
  for (int node = 1; node <= kNodes; ++node) {
    EXPECT_NE(last_controlword(r, node).value_or(0), cia402::cw::kEnableOperation)
        << "node " << node;
  }
  expect_every_drive_stopped(stop_drives());
}

// A drive faults during motion: the others follow the controller's stop, every drive ends
// disabled, the run names the EMCY and exits 1.
TEST_F(FailSafeVcan, DriveFaultDuringMotionStopsEveryDrive) {
  start_drives({"--fault-after-enable", "2@1.5"});
  auto ctl = start_ctl(run_args("0"));
  wait_enabled();
  const auto status = ctl->wait(120s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 1) << ctl->err();
  EXPECT_NE(ctl->out().find("EMCY error code 0x2310"), std::string::npos)
      << ctl->out() << ctl->err();
  const Records r = recorder_->snapshot();
  const auto emcy = first_time(r, [](const Frame& f) { return is_emcy(f, 2, 0x2310); });
  ASSERT_TRUE(emcy.has_value());
  const auto stopped = all_stopped_at(r, *emcy);
  ASSERT_TRUE(stopped.has_value());
  std::printf("[bound] drive fault in motion: EMCY to every drive stopped %.0f ms (bound 10000)\n",
              ms(*stopped - *emcy));
  EXPECT_LT(ms(*stopped - *emcy), 10000.0);
  for (int node = 1; node <= kNodes; ++node) {
    EXPECT_EQ(last_state(r, node).value_or(cia402::State::unknown),
              node == 2 ? cia402::State::fault : cia402::State::switch_on_disabled)
        << "node " << node;
  }
  (void)stop_drives();
}

// kill -9 of the drives mid-run: the run names the lost feedback, prints its summary and exits 1
// promptly (was: 5.75 s of "deactivate ..." and exit 2 without the reason).
TEST_F(FailSafeVcan, DrivesKilledIsNamedAndExits1Promptly) {
  start_drives();
  auto ctl = start_ctl(run_args("0"));
  wait_enabled();
  std::this_thread::sleep_for(500ms);
  const auto killed = Clock::now();
  const auto killed_rt = realtime_now();
  drives_->signal(SIGKILL);
  (void)drives_->wait(5s);
  drives_.reset();
  const auto status = ctl->wait(60s);
  ASSERT_TRUE(status.has_value());
  const double exit_ms = std::chrono::duration<double, std::milli>(ctl->ended() - killed).count();
  std::printf("[bound] drives killed: kill to kr210ctl exit %.0f ms (bound 5000)\n", exit_ms);
  EXPECT_EQ(*status, 1) << ctl->err();
  const std::string out = ctl->out();
  EXPECT_NE(out.find("run: cycles"), std::string::npos) << "no summary:\n" << out << ctl->err();
  // The first check to see it names it: the backend's TPDO or heartbeat check, or the
  // controller's stale-feedback bound when the guest stalled the loop past that first.
  EXPECT_TRUE(out.find("TPDO") != std::string::npos || out.find("heartbeat") != std::string::npos ||
              out.find("feedback_stale") != std::string::npos)
      << out;
  EXPECT_LT(exit_ms, 5000.0);
  // The master's reaction on the bus: no drive is left commanded to Operation enabled (quick stop
  // when the backend saw the loss first, the disable of the deactivation in any case).
  const Records r = recorder_->snapshot();
  for (int node = 1; node <= kNodes; ++node) {
    const auto cw = last_controlword(r, node);
    ASSERT_TRUE(cw.has_value());
    EXPECT_TRUE(*cw == cia402::cw::kQuickStop || *cw == cia402::cw::kDisableVoltage)
        << "node " << node << " last controlword 0x" << std::hex << *cw;
  }
  (void)killed_rt;
}

/// Waits until the telemetry file has `rows` complete rows (the loop is running and writing).
bool wait_for_rows(const std::string& path, std::size_t rows, std::chrono::seconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    const std::string text = slurp(path);
    if (static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) > rows) {
      return true;
    }
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

/// SIGINT or SIGTERM to a moving run / pick-place: a controlled stop, every drive disabled, the
/// telemetry complete. Returns the time from the signal to every drive stopped [ms].
double signal_stops_every_drive(FailSafeVcan& t, ChildProcess& ctl, BusRecorder& recorder,
                                int signal_number) {
  const auto sent = realtime_now();
  ctl.signal(signal_number);
  const auto status = ctl.wait(60s);
  EXPECT_TRUE(status.has_value());
  std::this_thread::sleep_for(200ms);
  const Records r = recorder.snapshot();
  const auto stopped = all_stopped_at(r, sent);
  EXPECT_TRUE(stopped.has_value()) << ctl.err();
  for (int node = 1; node <= kNodes; ++node) {
    EXPECT_EQ(last_state(r, node).value_or(cia402::State::unknown),
              cia402::State::switch_on_disabled)
        << "node " << node;
    EXPECT_EQ(last_controlword(r, node).value_or(0xFFFF), cia402::cw::kDisableVoltage);
  }
  (void)t;
  return stopped ? ms(*stopped - sent) : -1.0;
}

// SIGINT to `run`: its documented contract is a controlled stop and exit 0.
TEST_F(FailSafeVcan, SigintToRunStopsInAControlledWayAndExits0) {
  start_drives();
  auto ctl = start_ctl(run_args("0"));
  wait_enabled();
  std::this_thread::sleep_for(1s);
  const double t = signal_stops_every_drive(*this, *ctl, *recorder_, SIGINT);
  std::printf("[bound] run SIGINT: signal to every drive disabled %.0f ms (bound 10000)\n", t);
  EXPECT_GE(t, 0.0);
  EXPECT_LT(t, 10000.0);
  EXPECT_EQ(ctl->wait(1s).value_or(-1), 0) << ctl->err();
  EXPECT_NE(ctl->out().find("signal 2"), std::string::npos) << ctl->out();
  expect_every_drive_stopped(stop_drives());
}

void expect_complete_telemetry(const std::string& path) {
  const std::string text = slurp(path);
  ASSERT_FALSE(text.empty()) << path;
  EXPECT_EQ(text.back(), '\n') << "torn last line in " << path;
  std::istringstream lines(text);
  std::string header;
  std::getline(lines, header);
  const auto columns = std::count(header.begin(), header.end(), ',');
  std::string line;
  std::size_t rows = 0;
  while (std::getline(lines, line)) {
    ASSERT_EQ(std::count(line.begin(), line.end(), ','), columns) << "row " << rows;
    ++rows;
  }
  EXPECT_GT(rows, 200u);
}

// SIGINT / SIGTERM to pick-place on the drive bus: a controlled stop, drives disabled, telemetry
// complete, and exit 1 naming the signal: the job was not done (was: exit 130, drives enabled,
// a torn telemetry line).
TEST_F(FailSafeVcan, SigintToPickPlaceStopsDisablesAndExits1) {
  start_drives();
  auto ctl = start_ctl(pick_place_args());
  wait_enabled();
  // pick-place plans after enabling: wait for the loop to run and write telemetry (into
  // FILE.part while the run lasts; FILE is the merged result at the end).
  ASSERT_TRUE(wait_for_rows(dir_ + "/pick.csv.part", 200, 90s)) << ctl->err();
  const double t = signal_stops_every_drive(*this, *ctl, *recorder_, SIGINT);
  std::printf("[bound] pick-place SIGINT: signal to every drive disabled %.0f ms (bound 10000)\n",
              t);
  EXPECT_LT(t, 10000.0);
  EXPECT_EQ(ctl->wait(1s).value_or(-1), 1) << ctl->err();
  EXPECT_NE(ctl->out().find("stopped by signal 2 (SIGINT)"), std::string::npos) << ctl->out();
  expect_complete_telemetry(dir_ + "/pick.csv");
  expect_every_drive_stopped(stop_drives());
}

TEST_F(FailSafeVcan, SigtermToPickPlaceStopsDisablesAndExits1) {
  start_drives();
  auto ctl = start_ctl(pick_place_args());
  wait_enabled();
  // pick-place plans after enabling: wait for the loop to run and write telemetry (into
  // FILE.part while the run lasts; FILE is the merged result at the end).
  ASSERT_TRUE(wait_for_rows(dir_ + "/pick.csv.part", 200, 90s)) << ctl->err();
  const double t = signal_stops_every_drive(*this, *ctl, *recorder_, SIGTERM);
  std::printf("[bound] pick-place SIGTERM: signal to every drive disabled %.0f ms (bound 10000)\n",
              t);
  EXPECT_LT(t, 10000.0);
  EXPECT_EQ(ctl->wait(1s).value_or(-1), 1) << ctl->err();
  EXPECT_NE(ctl->out().find("stopped by signal 15 (SIGTERM)"), std::string::npos) << ctl->out();
  expect_complete_telemetry(dir_ + "/pick.csv");
  expect_every_drive_stopped(stop_drives());
}

/// The drives' watchdog: after the master's last heartbeat (0x77F), every node sends EMCY 0x8130
/// and ends stopped. Returns the longest last-heartbeat-to-EMCY time [ms].
double expect_watchdog_stopped_every_drive(FailSafeVcan& t, BusRecorder& recorder,
                                           std::map<int, std::string> states) {
  std::this_thread::sleep_for(2500ms);  // > drive_heartbeat_consumer_ms (1000) of the guest
  const Records r = recorder.snapshot();
  std::chrono::nanoseconds last_master{0};
  for (const auto& rec : r) {
    if (rec.frame.id == 0x77F) {
      last_master = rec.t;
    }
  }
  EXPECT_GT(last_master.count(), 0) << "the master never sent its heartbeat";
  double worst = -1.0;
  for (int node = 1; node <= kNodes; ++node) {
    const auto emcy = first_time(
        r, [node](const Frame& f) { return is_emcy(f, node, cia402::kEmcyHeartbeatLost); },
        last_master);
    EXPECT_TRUE(emcy.has_value()) << "node " << node << " sent no EMCY 0x8130";
    if (emcy) {
      worst = std::max(worst, ms(*emcy - last_master));
    }
  }
  (void)t;
  (void)states;
  return worst;
}

// kill -9 of kr210ctl while the arm moves: nobody is left to disable the drives; their own
// watchdog of the master's heartbeat (configured at bring-up) stops them (was: enabled forever).
TEST_F(FailSafeVcan, SigkillOfTheControllerLeavesTheDrivesStoppedByTheirWatchdog) {
  start_drives();
  auto ctl = start_ctl(run_args("0"));
  wait_enabled();
  std::this_thread::sleep_for(1s);
  ctl->signal(SIGKILL);
  EXPECT_EQ(ctl->wait(10s).value_or(-1), 128 + SIGKILL);
  const double worst = expect_watchdog_stopped_every_drive(*this, *recorder_, {});
  std::printf(
      "[bound] kr210ctl SIGKILL: last master heartbeat to EMCY 0x8130 of every drive %.0f ms "
      "(consumer 1000 ms, bound 2000)\n",
      worst);
  EXPECT_LT(worst, 2000.0);
  const auto states = stop_drives();
  expect_every_drive_stopped(states);
  EXPECT_NE(slurp(dir_ + "/drives.err").find("watchdog trips 1"), std::string::npos);
}

/// A crash of the control thread (KR210_TEST_CRASH): the crash handler sends quick stop, then
/// disable voltage; exit 1 naming the signal.
void crash_test(FailSafeVcan& t, BusRecorder& recorder, ChildProcess& ctl,
                const char* signal_text) {
  const auto status = ctl.wait(60s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 1) << ctl.err();
  EXPECT_NE(ctl.err().find(std::string("fatal: ") + signal_text), std::string::npos) << ctl.err();
  EXPECT_NE(ctl.err().find("drives sent quick stop"), std::string::npos) << ctl.err();
  std::this_thread::sleep_for(200ms);
  const Records r = recorder.snapshot();
  for (int node = 1; node <= kNodes; ++node) {
    EXPECT_EQ(last_controlword(r, node).value_or(0xFFFF), cia402::cw::kDisableVoltage)
        << "node " << node;
    EXPECT_TRUE(first_time(
        r,
        [node](const Frame& f) { return is_rpdo1(f, node) && u16(f) == cia402::cw::kQuickStop; }))
        << "node " << node;
  }
  (void)t;
}

TEST_F(FailSafeVcan, SegfaultOfTheControlThreadStopsTheDrives) {
  start_drives();
  auto ctl = start_ctl(run_args("0"), {"KR210_TEST_CRASH=segv@1.0"});
  wait_enabled();
  crash_test(*this, *recorder_, *ctl, "SIGSEGV");
  expect_every_drive_stopped(stop_drives());
}

TEST_F(FailSafeVcan, ExceptionEscapingTheControlThreadStopsTheDrives) {
  start_drives();
  auto ctl = start_ctl(run_args("0"), {"KR210_TEST_CRASH=throw@1.0"});
  wait_enabled();
  crash_test(*this, *recorder_, *ctl, "SIGABRT");
  EXPECT_NE(ctl->err().find("an exception escaping the control thread"), std::string::npos)
      << ctl->err();
  expect_every_drive_stopped(stop_drives());
}

}  // namespace
}  // namespace kr210::can_backend

namespace kr210::can_backend {
namespace {

// SIGHUP joins SIGINT and SIGTERM: a controlled stop, every drive disabled, exit 0.
TEST_F(FailSafeVcan, SighupToRunStopsInAControlledWayAndExits0) {
  start_drives();
  auto ctl = start_ctl(run_args("0"));
  wait_enabled();
  std::this_thread::sleep_for(1s);
  const double t = signal_stops_every_drive(*this, *ctl, *recorder_, SIGHUP);
  std::printf("[bound] run SIGHUP: signal to every drive disabled %.0f ms (bound 10000)\n", t);
  EXPECT_GE(t, 0.0);
  EXPECT_LT(t, 10000.0);
  EXPECT_EQ(ctl->wait(1s).value_or(-1), 0) << ctl->err();
  EXPECT_NE(ctl->out().find("signal 1"), std::string::npos) << ctl->out();
  expect_every_drive_stopped(stop_drives());
}

// The time from the master's last "enable operation" to every drive's first "disable voltage"
// after it: how long the drives went on under an enabled master once the crash had happened.
double last_enable_to_all_disabled_ms(const Records& r) {
  std::chrono::nanoseconds last_enable{0};
  for (const auto& rec : r) {
    for (int node = 1; node <= kNodes; ++node) {
      if (is_rpdo1(rec.frame, node) && u16(rec.frame) == cia402::cw::kEnableOperation) {
        last_enable = rec.t;
      }
    }
  }
  std::chrono::nanoseconds all{0};
  for (int node = 1; node <= kNodes; ++node) {
    const auto t = first_time(
        r,
        [node](const Frame& f) {
          return is_rpdo1(f, node) && u16(f) == cia402::cw::kDisableVoltage;
        },
        last_enable);
    if (!t || *t < last_enable) {
      return -1.0;
    }
    all = std::max(all, *t);
  }
  return ms(all - last_enable);
}

// A stack overflow of the control thread (as a parser fed a body nested hundreds deep would run):
// the handler runs on its alternate stack; quick stop and disable voltage from the master's own
// frames (quick stop to disable within 50 ms), exit 1 (was: no handler at all, the drives'
// watchdog 1 s later).
TEST_F(FailSafeVcan, StackOverflowOfTheControlThreadStopsTheDrivesWithin50ms) {
  start_drives();
  auto ctl = start_ctl(run_args("0"), {"KR210_TEST_CRASH=overflow@1.0"});
  wait_enabled();
  crash_test(*this, *recorder_, *ctl, "SIGSEGV");
  const Records r = recorder_->snapshot();
  // The fault is the SIGSEGV at the guard page; the runaway recursion before it (8 MiB of stack
  // pages touched, slow in the emulated guest) is not. The handler's first frame is its quick
  // stop: from there to every drive disabled is the handler's part.
  const auto quick = first_time(r, [](const Frame& f) {
    for (int node = 1; node <= kNodes; ++node) {
      if (is_rpdo1(f, node) && u16(f) == cia402::cw::kQuickStop) {
        return true;
      }
    }
    return false;
  });
  ASSERT_TRUE(quick.has_value());
  std::chrono::nanoseconds all{0};
  for (int node = 1; node <= kNodes; ++node) {
    const auto t = first_time(
        r,
        [node](const Frame& f) {
          return is_rpdo1(f, node) && u16(f) == cia402::cw::kDisableVoltage;
        },
        *quick);
    ASSERT_TRUE(t.has_value()) << "node " << node;
    all = std::max(all, *t);
  }
  const double handler_ms = ms(all - *quick);
  const double since_enable_ms = last_enable_to_all_disabled_ms(r);
  std::printf(
      "[bound] stack overflow: quick stop to every drive disabled %.1f ms (bound 50); "
      "last enable to every drive disabled %.1f ms (incl. the recursion; the drives' "
      "watchdog would take 1000+)\n",
      handler_ms, since_enable_ms);
  EXPECT_LT(handler_ms, 50.0);
  EXPECT_GE(since_enable_ms, 0.0);
  EXPECT_LT(since_enable_ms, 1000.0);
  expect_every_drive_stopped(stop_drives());
}

// quick_stop_option 5 keeps a drive in Quick stop active, where "enable operation" takes it back
// to Operation enabled (CiA 402 transition 16). Another thread crashes while the loop runs on:
// the handler halts the loop's sending first, so no 0x000F follows its quick stop (was: the loop
// sent 0x000F 2 ms after it and the drives followed moving targets for 48 ms).
TEST_F(FailSafeVcan, QuickStopOption5NoEnableFollowsTheCrashHandlersQuickStop) {
  const std::string config = dir_ + "/can-qs5.yaml";
  {
    std::string text = slurp(bus_config());
    const auto at = text.find("quick_stop_option: 2");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 20, "quick_stop_option: 5");
    std::ofstream(config) << text;
  }
  start_drives();
  std::vector<std::string> args = run_args("0");
  for (std::size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] == "--can-config") {
      args[i + 1] = config;
    }
  }
  auto ctl = start_ctl(args, {"KR210_TEST_CRASH=segv-thread@1.0"});
  wait_enabled();
  crash_test(*this, *recorder_, *ctl, "SIGSEGV");
  const Records r = recorder_->snapshot();
  for (int node = 1; node <= kNodes; ++node) {
    const auto quick = first_time(r, [node](const Frame& f) {
      return is_rpdo1(f, node) && u16(f) == cia402::cw::kQuickStop;
    });
    ASSERT_TRUE(quick.has_value()) << "node " << node;
    int enables_after = 0;
    for (const auto& rec : r) {
      if (rec.t > *quick && is_rpdo1(rec.frame, node) &&
          u16(rec.frame) == cia402::cw::kEnableOperation) {
        ++enables_after;
      }
    }
    EXPECT_EQ(enables_after, 0) << "node " << node << ": 0x000F after the quick stop";
  }
  const double t = last_enable_to_all_disabled_ms(r);
  std::printf(
      "[bound] crash on another thread, quick_stop_option 5: last enable to every drive "
      "disabled %.1f ms (bound 50)\n",
      t);
  EXPECT_GE(t, 0.0);
  EXPECT_LT(t, 50.0);
  expect_every_drive_stopped(stop_drives());
}

}  // namespace
}  // namespace kr210::can_backend
