// `kr210ctl drives scan|status` end to end on a real vcan0 (tools/vcan-tests runs these in the
// qemu guest): the real kr210-drives and kr210ctl executables as processes, their --json parsed.
// A scan finds exactly the nodes that run, with the identity each was given; a 40-byte device
// name comes through segmented SDO (the drives' candump log shows the segments); an SDO abort and
// an EMCY each show up by name beside their raw codes.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include "child_process.hpp"
#include "vcan.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using kr210::can_backend::test::vcan_name;

using kr210::testing::ChildProcess;
using kr210::testing::slurp;

using namespace std::chrono_literals;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string bus_config() {
  return std::string(KR210_SOURCE_DIR) + "/tools/vm/can-vcan.yaml";
}

class DrivesCommandsVcan : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(KR210_DRIVES_EXE).empty()) {
      GTEST_SKIP() << "kr210-drives is not built (KR210_BUILD_EMULATOR_TOOL=OFF)";
    }
    const char* tmp = std::getenv("TMPDIR");
    dir_ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/kr210-drives-cmd-" +
           std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    ::mkdir(dir_.c_str(), 0755);
  }
  void TearDown() override {
    if (drives_) {
      drives_->signal(SIGTERM);
      (void)drives_->wait(10s);
    }
  }

  void start_drives(const std::vector<std::string>& extra) {
    std::vector<std::string> argv = {KR210_DRIVES_EXE, "--interface", vcan_name(), "--config",
                                     bus_config(),     "--log",       log_path()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    drives_ = std::make_unique<ChildProcess>(argv, dir_ + "/drives.out", dir_ + "/drives.err");
    // kr210-drives opens the bus before it logs; give it time to boot on the slow guest.
    const auto end = Clock::now() + 10s;
    while (slurp(dir_ + "/drives.err").find("node(s) on") == std::string::npos &&
           Clock::now() < end) {
      std::this_thread::sleep_for(20ms);
    }
    ASSERT_NE(slurp(dir_ + "/drives.err").find("node(s) on"), std::string::npos)
        << slurp(dir_ + "/drives.err");
  }

  /// Runs kr210ctl to its end; returns its exit status, stdout in `out`, stderr in `err`.
  int ctl(const std::vector<std::string>& args, std::string& out, std::string& err) {
    std::vector<std::string> argv = {KR210_CTL_EXE};
    argv.insert(argv.end(), args.begin(), args.end());
    ChildProcess c(argv, dir_ + "/ctl.out", dir_ + "/ctl.err");
    const auto status = c.wait(120s);
    out = c.out();
    err = c.err();
    return status.value_or(-1);
  }

  Json ctl_json(const std::vector<std::string>& args, int expect_status) {
    std::string out;
    std::string err;
    const int status = ctl(args, out, err);
    EXPECT_EQ(status, expect_status) << err;
    Json j;
    try {
      j = Json::parse(out);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "stdout is not JSON (" << e.what() << "): " << out << "\nstderr: " << err;
    }
    return j;
  }

  std::string log_path() const { return dir_ + "/bus.log"; }

  std::string dir_;
  std::unique_ptr<ChildProcess> drives_;
};

std::vector<std::string> common() {
  return {"--can-config", bus_config(), "--interface", vcan_name(), "--json"};
}

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

const Json* node_entry(const Json& j, int node) {
  for (const Json& n : j["nodes"]) {
    if (n["node"] == node) {
      return &n;
    }
  }
  return nullptr;
}

TEST_F(DrivesCommandsVcan, ScanFindsExactlyTheConfiguredNodesWithTheirIdentity) {
  start_drives({"--nodes", "1-6", "--product-code", "3=0x00402299", "--vendor-id", "0x00000A1B",
                "--revision", "5=0x00030004"});
  const Json j = ctl_json(with({"drives", "scan"}, common()), 0);
  ASSERT_TRUE(j.contains("found")) << j.dump();
  EXPECT_EQ(j["found"], Json({1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(j["configured_missing"], Json::array());
  for (int node = 1; node <= 6; ++node) {
    const Json* n = node_entry(j, node);
    ASSERT_NE(n, nullptr) << node;
    EXPECT_EQ((*n)["joint"], node);
    EXPECT_EQ((*n)["device_type"], 0x00020192);
    EXPECT_EQ((*n)["identity"]["vendor_id"], 0x00000A1B);
    EXPECT_EQ((*n)["identity"]["product_code"], node == 3 ? 0x00402299 : 0x00402210) << node;
    EXPECT_EQ((*n)["identity"]["revision"], node == 5 ? 0x00030004 : 0x00010002) << node;
    EXPECT_EQ((*n)["identity"]["serial"], 0x20260000 + node);
    EXPECT_EQ((*n)["device_name"], "kr210-drives CiA 402 servo (emulated)");
    EXPECT_EQ((*n)["hardware_version"], "emulated rev B");
    EXPECT_EQ((*n)["software_version"], "kr210-drives 1.2");
    EXPECT_EQ((*n)["errors"], Json::array());
    EXPECT_EQ((*n)["nmt_state"], "pre-operational");
  }
}

TEST_F(DrivesCommandsVcan, ScanOfAPartialBusNamesTheMissingNodeAndExits1) {
  start_drives({"--nodes", "1-5"});
  const Json j = ctl_json(with({"drives", "scan"}, common()), 1);
  EXPECT_EQ(j["found"], Json({1, 2, 3, 4, 5}));
  EXPECT_EQ(j["configured_missing"], Json({6}));
  EXPECT_EQ(j["exit_status"], 1);
}

TEST_F(DrivesCommandsVcan, AFortyByteDeviceNameReadsThroughSegmentedSdo) {
  const std::string name = "KR210 A2 servo, 40-byte name, segmented!";
  ASSERT_EQ(name.size(), 40u);
  start_drives({"--nodes", "1-6", "--device-name", "2=" + name});
  const Json j = ctl_json(with({"drives", "scan"}, common()), 0);
  const Json* n = node_entry(j, 2);
  ASSERT_NE(n, nullptr) << j.dump();
  EXPECT_EQ((*n)["device_name"], name);
  // On the bus: the initiate answer is segmented with the size (41, 0x1008:00, 40 bytes), then
  // come 6 upload segment requests to node 2 (ccs 3 with toggle 0 / 1: 60 / 70).
  const std::string log = slurp(log_path());
  EXPECT_NE(log.find("582#4108100028000000"), std::string::npos) << "no segmented initiate";
  std::size_t segments = 0;
  for (std::size_t at = log.find(" 602#"); at != std::string::npos;
       at = log.find(" 602#", at + 1)) {
    const std::string cmd = log.substr(at + 5, 2);
    segments += cmd == "60" || cmd == "70" ? 1 : 0;
  }
  EXPECT_GE(segments, 6u) << "40 bytes need 6 segments of 7";
}

TEST_F(DrivesCommandsVcan, AnSdoAbortShowsUpByName) {
  // Node 4 has no hardware version object: its read aborts with 0x06020000.
  start_drives({"--nodes", "1-6", "--hardware-version", "4="});
  const Json j = ctl_json(with({"drives", "scan"}, common()), 0);
  const Json* n = node_entry(j, 4);
  ASSERT_NE(n, nullptr) << j.dump();
  EXPECT_TRUE((*n)["hardware_version"].is_null());
  ASSERT_EQ((*n)["errors"].size(), 1u) << n->dump();
  const Json& e = (*n)["errors"][0];
  EXPECT_EQ(e["object"], "0x1009:00");
  EXPECT_EQ(e["abort_code"], 0x06020000);
  EXPECT_EQ(e["abort_hex"], "0x06020000");
  EXPECT_EQ(e["abort"], "object does not exist in the object dictionary");
  // The text output and the log name it too.
  std::string out;
  std::string err;
  EXPECT_EQ(
      ctl({"drives", "scan", "--can-config", bus_config(), "--interface", vcan_name()}, out, err),
      0)
      << err;
  EXPECT_NE(out.find("0x1009:00: 0x06020000 (object does not exist in the object dictionary)"),
            std::string::npos)
      << out;
  EXPECT_NE(err.find("aborted with 0x06020000 (object does not exist in the object dictionary)"),
            std::string::npos)
      << err;
}

TEST_F(DrivesCommandsVcan, AnEmcyShowsUpByNameInStatus) {
  // status listens first; then the drives come up and node 2 reports a DC link over-voltage 1 s
  // later, inside the window however slowly the guest starts either program (a fault timed from
  // the drives' start alone could come before status listened).
  std::vector<std::string> argv = {KR210_CTL_EXE};
  for (const auto& a : with({"drives", "status", "--listen-ms", "8000"}, common())) {
    argv.push_back(a);
  }
  ChildProcess status(argv, dir_ + "/ctl.out", dir_ + "/ctl.err");
  const auto listening_by = Clock::now() + 60s;
  while (status.err().find("drives status: listening") == std::string::npos && status.running() &&
         Clock::now() < listening_by) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_NE(status.err().find("drives status: listening"), std::string::npos) << status.err();
  start_drives({"--nodes", "1-6", "--fault", "2@1", "--fault-code", "0x3210"});
  ASSERT_EQ(status.wait(120s), 0) << status.err();
  Json j;
  ASSERT_NO_THROW(j = Json::parse(status.out())) << status.out() << status.err();
  const Json* n = node_entry(j, 2);
  ASSERT_NE(n, nullptr) << j.dump();
  EXPECT_EQ((*n)["cia402_state"], "fault");
  ASSERT_TRUE((*n)["last_emcy"].is_object()) << n->dump();
  EXPECT_EQ((*n)["last_emcy"]["code"], 0x3210);
  EXPECT_EQ((*n)["last_emcy"]["hex"], "0x3210");
  EXPECT_EQ((*n)["last_emcy"]["name"], "DC link over-voltage");
  EXPECT_EQ((*n)["error_code"]["name"], "DC link over-voltage");
  ASSERT_EQ((*n)["error_history"].size(), 1u);
  EXPECT_EQ((*n)["error_history"][0]["code"], 0x3210);
  EXPECT_EQ((*n)["error_history"][0]["name"], "DC link over-voltage");
  EXPECT_NE(std::find((*n)["statusword_bits"].begin(), (*n)["statusword_bits"].end(), "fault"),
            (*n)["statusword_bits"].end());
  // Voltage class: the error register has the generic and voltage bits.
  EXPECT_EQ((*n)["error_register_bits"], Json({"generic", "voltage"}));
  const Json* other = node_entry(j, 1);
  ASSERT_NE(other, nullptr);
  EXPECT_EQ((*other)["cia402_state"], "switch on disabled");
  EXPECT_TRUE((*other)["last_emcy"].is_null());
  EXPECT_EQ((*other)["error_history"], Json::array());
  EXPECT_EQ((*other)["mode_display_name"], "cyclic synchronous position");
}

}  // namespace
