// Commissioning, end to end on a real vcan0 (tools/vcan-tests runs these in the qemu guest): the
// real kr210-drives and `kr210ctl drives ...` as processes. kr210-drives' --log records every
// frame it received and sent (candump -L), which tells what the master wrote and when; its exit
// summary gives each drive's final CiA 402 state, which must be disabled on every path.
#include <gtest/gtest.h>
#include "child_process.hpp"
#include "vcan.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

using kr210::can_backend::test::vcan_name;

using kr210::testing::ChildProcess;
using kr210::testing::slurp;

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

/// One frame of a candump -L log line "(t) vcan0 603#2B406000...".
struct LoggedFrame {
  unsigned id = 0;
  std::vector<unsigned> data;
};

std::vector<LoggedFrame> read_log(const std::string& path) {
  std::vector<LoggedFrame> frames;
  std::istringstream lines(slurp(path));
  std::string line;
  while (std::getline(lines, line)) {
    const auto space = line.rfind(' ');
    const auto hash = line.find('#', space);
    if (space == std::string::npos || hash == std::string::npos) {
      continue;
    }
    LoggedFrame f;
    f.id = static_cast<unsigned>(std::stoul(line.substr(space + 1, hash - space - 1), nullptr, 16));
    const std::string hex = line.substr(hash + 1);
    for (std::size_t i = 0; i + 1 < hex.size() && hex[i] != 'R' && hex[i] != '#'; i += 2) {
      f.data.push_back(static_cast<unsigned>(std::stoul(hex.substr(i, 2), nullptr, 16)));
    }
    frames.push_back(f);
  }
  return frames;
}

bool is_sdo_download(const LoggedFrame& f, int node) {
  // Client -> server, ccs 1 (initiate download: 0x2X).
  return f.id == static_cast<unsigned>(0x600 + node) && !f.data.empty() &&
         (f.data[0] & 0xE0u) == 0x20u;
}
unsigned sdo_index(const LoggedFrame& f) {
  return f.data.size() >= 3 ? f.data[1] | (f.data[2] << 8) : 0;
}
long long sdo_value(const LoggedFrame& f) {
  return f.data.size() >= 8
             ? static_cast<long long>(f.data[4] | (f.data[5] << 8) | (f.data[6] << 16) |
                                      (static_cast<unsigned long>(f.data[7]) << 24))
             : 0;
}
/// CiA 402 states a node reported in its TPDO1 (statusword in bytes 0-1) over the log.
std::vector<unsigned> statuswords(const std::vector<LoggedFrame>& log, int node) {
  std::vector<unsigned> out;
  for (const LoggedFrame& f : log) {
    if (f.id == static_cast<unsigned>(0x180 + node) && f.data.size() >= 2) {
      out.push_back(f.data[0] | (f.data[1] << 8));
    }
  }
  return out;
}

class CommissioningVcan : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(KR210_DRIVES_EXE).empty()) {
      GTEST_SKIP() << "kr210-drives is not built (KR210_BUILD_EMULATOR_TOOL=OFF)";
    }
    const char* tmp = std::getenv("TMPDIR");
    dir_ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/kr210-commissioning-" +
           std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    ::mkdir(dir_.c_str(), 0755);
  }

  /// The guest's bus file with `from` replaced by `to` (each must exist), written to the test's
  /// folder; returns its path.
  std::string bus_file(const std::vector<std::pair<std::string, std::string>>& edits) {
    std::string text = slurp(std::string(KR210_SOURCE_DIR) + "/tools/vm/can-vcan.yaml");
    for (const auto& [from, to] : edits) {
      const auto pos = text.find(from);
      EXPECT_NE(pos, std::string::npos) << from;
      if (pos != std::string::npos) {
        text.replace(pos, from.size(), to);
      }
    }
    const std::string path = dir_ + "/can.yaml";
    std::ofstream(path) << text;
    return path;
  }

  static std::string node_entry(int joint) {
    static const char* gears[] = {"160.0", "160.0", "147.0", "101.0", "101.0", "72.0"};
    static const char* dirs[] = {"1", "1", "1", "-1", "1", "-1"};
    return "{joint: " + std::to_string(joint) + ", node_id: " + std::to_string(joint) +
           ", counts_per_motor_turn: 1048576, gear_ratio: " + gears[joint - 1] +
           ", direction: " + dirs[joint - 1] + ", zero_offset_counts: 0";
  }
  /// Edit adding `keys` to joint N's entry.
  static std::pair<std::string, std::string> node_keys(int joint, const std::string& keys) {
    return {node_entry(joint) + "}", node_entry(joint) + ", " + keys + "}"};
  }

  void start_drives(const std::string& config, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {KR210_DRIVES_EXE, "--interface", vcan_name(),      "--config",
                                     config,           "--log",       dir_ + "/bus.log"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    drives_ = std::make_unique<ChildProcess>(argv, dir_ + "/drives.out", dir_ + "/drives.err");
    std::this_thread::sleep_for(1500ms);  // boot-up heartbeats out, SDO server listening
  }

  /// `kr210ctl drives ARGS --json` (text without `json`) to its end; returns the exit status.
  int ctl(const std::string& config, std::vector<std::string> args, bool json = true) {
    std::vector<std::string> argv = {KR210_CTL_EXE, "drives"};
    argv.insert(argv.end(), args.begin(), args.end());
    for (const std::string& a :
         {std::string("--can-config"), config, std::string("--interface"), vcan_name()}) {
      argv.push_back(a);
    }
    if (json) {
      argv.emplace_back("--json");
    }
    ctl_ = std::make_unique<ChildProcess>(argv, dir_ + "/ctl.out", dir_ + "/ctl.err");
    const auto status = ctl_->wait(120s);
    EXPECT_TRUE(status.has_value()) << "kr210ctl drives did not end";
    return status.value_or(-1);
  }
  nlohmann::json ctl_json() const {
    try {
      return nlohmann::json::parse(ctl_->out());
    } catch (const std::exception& e) {
      ADD_FAILURE() << "stdout is not JSON: " << ctl_->out() << "\nstderr: " << ctl_->err();
      return {};
    }
  }

  /// Ends the drives; each node's final state from their summary; the bus log.
  std::map<int, std::string> stop_drives() {
    std::map<int, std::string> states;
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
    log_ = read_log(dir_ + "/bus.log");
    return states;
  }

  void expect_every_drive_disabled(const std::map<int, std::string>& states) {
    ASSERT_EQ(states.size(), 6u) << drives_->err();
    for (const auto& [node, state] : states) {
      EXPECT_TRUE(state == "switch on disabled" || state == "fault")
          << "node " << node << " ended in '" << state << "'";
    }
  }

  std::string dir_;
  std::unique_ptr<ChildProcess> drives_;
  std::unique_ptr<ChildProcess> ctl_;
  std::vector<LoggedFrame> log_;
};

TEST_F(CommissioningVcan, WrongProductCodeIsRefusedBeforeAnyWrite) {
  // kr210-drives' own vendor id (0x00000A1B) and the product code of a KR210 axis drive.
  const std::string config =
      bus_file({node_keys(3, "identity: {vendor_id: 0x00000A1B, product_code: 0x00402210}")});
  start_drives(config, {"--product-code", "3=0x999"});
  EXPECT_EQ(ctl(config, {"enable"}), 1) << ctl_->err();
  const nlohmann::json out = ctl_json();
  const std::string error = out.value("error", "");
  EXPECT_NE(error.find("node 3"), std::string::npos) << error;
  EXPECT_NE(error.find("product code 0x00000999"), std::string::npos) << error;  // found
  EXPECT_NE(error.find("product code 0x00402210"), std::string::npos) << error;  // expected
  expect_every_drive_disabled(stop_drives());
  int reads_of_node3 = 0;
  for (const LoggedFrame& f : log_) {
    EXPECT_FALSE(is_sdo_download(f, 3))
        << "an SDO write of 0x" << std::hex << sdo_index(f) << " went to the wrong drive";
    reads_of_node3 += f.id == 0x603 && !f.data.empty() && f.data[0] == 0x40 ? 1 : 0;
  }
  EXPECT_GE(reads_of_node3, 3);  // 0x1000 and 0x1018 subs 1..3 were read
}

TEST_F(CommissioningVcan, DriveWithoutCspIsRefusedNamingItsModes) {
  const std::string config = bus_file({});
  start_drives(config, {"--supported-modes", "5=0x25"});  // pp, pv, homing
  EXPECT_EQ(ctl(config, {"enable"}), 1) << ctl_->err();
  const std::string error = ctl_json().value("error", "");
  EXPECT_NE(error.find("node 5"), std::string::npos) << error;
  EXPECT_NE(error.find("cyclic synchronous position"), std::string::npos) << error;
  EXPECT_NE(error.find("profile position (pp), profile velocity (pv), homing (hm)"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("0x00000025"), std::string::npos) << error;
  expect_every_drive_disabled(stop_drives());
  for (const LoggedFrame& f : log_) {
    // Modes are checked on every drive before any is configured: nothing but "disable voltage"
    // (0x6040 = 0) after the refusal was written to any drive.
    for (int node = 1; node <= 6; ++node) {
      if (is_sdo_download(f, node)) {
        EXPECT_EQ(sdo_index(f), 0x6040u) << "node " << node;
        EXPECT_EQ(sdo_value(f) & 0xFFFF, 0);
      }
    }
  }
}

TEST_F(CommissioningVcan, StartUpWithStoStopsAtSwitchedOnAndSaysSo) {
  const std::string config = bus_file({});
  start_drives(config, {"--sto", "4"});
  EXPECT_EQ(ctl(config, {"enable"}), 1) << ctl_->err();
  const std::string error = ctl_json().value("error", "");
  EXPECT_NE(error.find("STO active on node 4"), std::string::npos) << error;
  EXPECT_NE(ctl_->err().find("STO active on node 4"), std::string::npos) << ctl_->err();
  const auto states = stop_drives();
  expect_every_drive_disabled(states);
  for (int node = 1; node <= 6; ++node) {
    bool switched_on = false;
    bool enabled = false;
    for (unsigned sw : statuswords(log_, node)) {
      switched_on = switched_on || (sw & 0x6Fu) == 0x23u;
      enabled = enabled || (sw & 0x6Fu) == 0x27u;
    }
    EXPECT_TRUE(switched_on) << "node " << node << " was configured and switched on";
    EXPECT_FALSE(enabled) << "node " << node << ": enabling is a separate step, refused with STO";
  }
}

// Text mode, as a person types them when something went wrong (issue 31, item 1): disable and
// reset-fault ended in a JSON type error with no per-node line; enable said "operation enabled"
// for every node though it ends with every drive disabled.
TEST_F(CommissioningVcan, ActionsInTextModeNameEveryNodeAndTheStateAtTheEnd) {
  const std::string config = bus_file({});
  start_drives(config);
  for (const std::string action : {"disable", "reset-fault", "enable"}) {
    EXPECT_EQ(ctl(config, {action}, false), 0) << action << ": " << ctl_->err();
    const std::string out = ctl_->out();
    EXPECT_EQ(ctl_->err().find("json.exception"), std::string::npos) << ctl_->err();
    for (int node = 1; node <= 6; ++node) {
      const std::string name =
          "node " + std::to_string(node) + " (A" + std::to_string(node) + "): ";
      EXPECT_NE(out.find(name), std::string::npos) << action << ":\n" << out;
    }
    if (action == "enable") {
      EXPECT_NE(out.find("every drive was enabled; then disabled, state at the end: switch on "
                         "disabled, switch on disabled"),
                std::string::npos)
          << out;
    } else {
      EXPECT_NE(out.find("switch on disabled"), std::string::npos) << action << ":\n" << out;
    }
  }
  expect_every_drive_disabled(stop_drives());
}

TEST_F(CommissioningVcan, HomingRunsOnlyWhereConfiguredOrAskedFor) {
  // Not configured: refused as bad input, and an enable never enters homing mode.
  {
    const std::string config = bus_file({});
    start_drives(config);
    EXPECT_EQ(ctl(config, {"home", "--joint", "3"}), 2);
    EXPECT_NE(ctl_json().value("error", "").find("homing: none"), std::string::npos) << ctl_->out();
    EXPECT_EQ(ctl(config, {"enable"}), 0) << ctl_->err();
    expect_every_drive_disabled(stop_drives());
    for (const LoggedFrame& f : log_) {
      for (int node = 1; node <= 6; ++node) {
        EXPECT_FALSE(is_sdo_download(f, node) && sdo_index(f) == 0x6060 && f.data[4] == 6)
            << "node " << node << " was put in homing mode without being asked";
      }
    }
  }
  // Configured on joints 1 (method 17: limit switch 200000 counts away) and 2 (37: here).
  const std::string config =
      bus_file({node_keys(1,
                          "homing: {method: 17, speed_switch: 400000, speed_zero: 10000, "
                          "acceleration: 1000000, offset_counts: -500, timeout_ms: 10000}"),
                node_keys(2, "homing: {method: 37, offset_counts: 1000}")});
  start_drives(config, {"--position", "2=500000"});
  EXPECT_EQ(ctl(config, {"home"}), 0) << ctl_->err();
  const nlohmann::json out = ctl_json();
  ASSERT_EQ(out["homed"].size(), 2u) << out.dump();
  EXPECT_EQ(out["homed"][0]["joint"], 1);
  EXPECT_EQ(out["homed"][0]["method"], 17);
  EXPECT_EQ(out["homed"][0]["position_after_counts"], -500);
  EXPECT_EQ(out["homed"][1]["joint"], 2);
  EXPECT_EQ(out["homed"][1]["position_before_counts"], 500000);
  EXPECT_EQ(out["homed"][1]["position_after_counts"], 1000);
  EXPECT_EQ(out["disabled"], true);
  expect_every_drive_disabled(stop_drives());
  for (const LoggedFrame& f : log_) {
    for (int node = 3; node <= 6; ++node) {
      EXPECT_FALSE(is_sdo_download(f, node) && sdo_index(f) == 0x6060 && f.data[4] == 6)
          << "node " << node << " has no homing configured";
    }
  }
}

TEST_F(CommissioningVcan, VendorObjectWriteIsVerifiedAndARefusalNamed) {
  const std::string ok_config =
      bus_file({{"\npdo:", "\nsdo:\n  - {index: 0x2100, sub: 0, type: u16, value: 150}\npdo:"}});
  start_drives(ok_config);
  EXPECT_EQ(ctl(ok_config, {"enable"}), 0) << ctl_->err();
  expect_every_drive_disabled(stop_drives());
  for (int node = 1; node <= 6; ++node) {
    bool written = false;
    bool read_back = false;
    for (const LoggedFrame& f : log_) {
      written = written || (is_sdo_download(f, node) && sdo_index(f) == 0x2100 &&
                            (sdo_value(f) & 0xFFFF) == 150);
      // The drive's upload response (0x4B: 2 bytes) of 0x2100 with 150, after the write.
      read_back = read_back ||
                  (written && f.id == static_cast<unsigned>(0x580 + node) && f.data.size() == 8 &&
                   f.data[0] == 0x4B && sdo_index(f) == 0x2100 && (sdo_value(f) & 0xFFFF) == 150);
    }
    EXPECT_TRUE(written) << "node " << node;
    EXPECT_TRUE(read_back) << "node " << node;
  }
  // A write the drive refuses (a read-only vendor object) fails the bring-up, naming it.
  const std::string bad_config =
      bus_file({node_keys(4, "sdo: [{index: 0x2101, sub: 0, type: u32, value: 1}]")});
  start_drives(bad_config);
  EXPECT_EQ(ctl(bad_config, {"enable"}), 1) << ctl_->err();
  const std::string error = ctl_json().value("error", "");
  EXPECT_NE(error.find("node 4"), std::string::npos) << error;
  EXPECT_NE(error.find("0x2101"), std::string::npos) << error;
  EXPECT_NE(error.find("read-only"), std::string::npos) << error;
  EXPECT_NE(error.find("line"), std::string::npos) << error;
  expect_every_drive_disabled(stop_drives());
}

TEST_F(CommissioningVcan, AbsolutePositionOutsideTheLimitsIsRefused) {
  const std::string config = bus_file({});
  // Joint A1 at gear 160: 2e9 counts is about 75 rad, far outside +-185 deg.
  start_drives(config, {"--position", "1=2000000000"});
  EXPECT_EQ(ctl(config, {"enable"}), 1) << ctl_->err();
  const std::string error = ctl_json().value("error", "");
  EXPECT_NE(error.find("joint A1"), std::string::npos) << error;
  EXPECT_NE(error.find("outside the joint limits"), std::string::npos) << error;
  expect_every_drive_disabled(stop_drives());
}

/// A logged frame with its time [s] (candump -L "(sec.usec)").
struct TimedFrame {
  double t_s = 0.0;
  LoggedFrame frame;
};
std::vector<TimedFrame> read_timed_log(const std::string& path) {
  std::vector<TimedFrame> out;
  std::istringstream lines(slurp(path));
  std::string line;
  const std::vector<LoggedFrame> frames = read_log(path);
  std::size_t i = 0;
  while (std::getline(lines, line) && i < frames.size()) {
    const auto space = line.rfind(' ');
    if (line.empty() || line[0] != '(' || space == std::string::npos ||
        line.find('#', space) == std::string::npos) {
      continue;  // read_log skipped it too
    }
    out.push_back({std::stod(line.substr(1)), frames[i++]});
  }
  return out;
}

// The real kr210-drives and `kr210ctl drives enable --hold` with a master-managed brake on node 1
// (0x60FE sub 1 in RPDO2): the bus log shows the output released only while the drive reports
// Operation enabled, engaged for at least engage_ms before the disable, and the drive's summary
// ends with the brake closed and no setpoint ever sent against it.
TEST_F(CommissioningVcan, MasterManagedBrakeIsReleasedOnlyWhileEnabledAndEngagedBeforeDisable) {
  const std::string config =
      bus_file({{"        - {index: 0x607A, sub: 0, bits: 32}   # target position [counts]\n",
                 "        - {index: 0x607A, sub: 0, bits: 32}   # target position [counts]\n"
                 "    - number: 2\n      transmission_type: 1\n      entries:\n"
                 "        - {index: 0x60FE, sub: 1, bits: 32}\n"},
                node_keys(1, "brake: {mode: master, release_ms: 80, engage_ms: 60}")});
  start_drives(config);
  EXPECT_EQ(ctl(config, {"enable", "--hold", "0.5"}), 0) << ctl_->err();
  const std::map<int, std::string> states = stop_drives();
  expect_every_drive_disabled(states);
  // The summary line of node 1: the brake as the drive ends, and the setpoints against it.
  std::istringstream lines(drives_->err());
  std::string line;
  std::string node1;
  while (std::getline(lines, line)) {
    if (line.rfind("node 1:", 0) == 0) {
      node1 = line;
    }
  }
  EXPECT_NE(node1.find("brake closed"), std::string::npos) << node1;
  EXPECT_NE(node1.find("setpoints against the brake 0"), std::string::npos) << node1;

  const std::vector<TimedFrame> log = read_timed_log(dir_ + "/bus.log");
  unsigned statusword = 0;
  int releases = 0;
  int released_while_not_enabled = 0;
  bool released = false;
  double engaged_at = -1.0;  // the first engaged output after the last release
  double disable_at = -1.0;  // the first controlword other than enable operation after that
  for (const TimedFrame& tf : log) {
    const LoggedFrame& f = tf.frame;
    if (f.id == 0x181 && f.data.size() >= 2) {
      statusword = f.data[0] | (f.data[1] << 8);
    } else if (f.id == 0x301 && f.data.size() == 4) {
      const bool engage = (f.data[0] & 1u) != 0;
      if (!engage) {
        released_while_not_enabled += (statusword & 0x6Fu) == 0x27u ? 0 : 1;
        if (!released) {
          ++releases;
        }
        engaged_at = -1.0;
        disable_at = -1.0;
      } else if (released) {
        engaged_at = tf.t_s;
      }
      released = !engage;
    } else if (f.id == 0x201 && f.data.size() >= 2 && engaged_at >= 0.0 && disable_at < 0.0 &&
               (f.data[0] | (f.data[1] << 8)) != 0x000Fu) {
      disable_at = tf.t_s;
    }
  }
  EXPECT_EQ(releases, 1) << "released once, after the enable";
  EXPECT_EQ(released_while_not_enabled, 0);
  EXPECT_FALSE(released) << "the last output sent engages the brake";
  ASSERT_GE(engaged_at, 0.0) << "no engaged output after the release";
  ASSERT_GE(disable_at, 0.0) << "no disable after the brake was engaged";
  EXPECT_GE(disable_at - engaged_at, 0.060) << "disabled before engage_ms had passed";
}

}  // namespace
