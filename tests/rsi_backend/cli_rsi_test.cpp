// kr210ctl --backend rsi against kr210-krc, both as processes on 127.0.0.1 (label timing: real
// time, both clocks running; skipped where the emulator tool is not built, as under ASan):
// pick-place completes the motion of a spawn target, and the emulated KRC ends on the
// <Stop>1</Stop> of its reply.
#include "child_process.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

namespace kr210::rsi {
namespace {

using namespace std::chrono_literals;

TEST(RsiCliTiming, PickPlaceAgainstTheEmulatedKrcCompletesTheMotion) {
#ifndef KR210_HAVE_KRC_TOOL
  GTEST_SKIP() << "kr210-krc is not built here (KR210_BUILD_EMULATOR_TOOL=OFF)";
#endif
  const auto dir = std::filesystem::path(KR210_BINARY_DIR) / "tests" / "rsi_backend" /
                   ("scratch-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const int port = 40000 + static_cast<int>(::getpid() % 20000);
  const std::string yaml = (dir / "rsi.yaml").string();
  std::ofstream(yaml) << "listen: {address: 127.0.0.1, port: " << port << "}\n"
                      << "sentype: KR210CTL\ncycle_ms: 4\nak_reference: aspos\n"
                      << "axiscorr: {lower_deg: [-185, -50, -210, -350, -125, -350], "
                         "upper_deg: [185, 85, 65, 350, 125, 350]}\n"
                      << "missed_cycle: {policy: count, max_consecutive: 10}\n"
                      << "silence_timeout_s: 0.2\nfirst_packet_timeout_s: 20\n"
                      << "kuka_axes: {sign: [-1, 1, 1, -1, 1, -1], offset_deg: [0, 90, -90, 0, "
                         "0, 0]}\n";
  const std::string bin = KR210_BINARY_DIR;
  testing::ChildProcess ctl({bin + "/tools/kr210ctl", "pick-place", "--backend", "rsi", "--clock",
                             "realtime", "--spawn", "2", "--speed", "50", "--json"},
                            (dir / "ctl.out").string(), (dir / "ctl.err").string(),
                            {"KR210_RSI_CONFIG=" + yaml});
  // The PC listens first; the KRC starts sending once the program reaches RSI_ON.
  std::this_thread::sleep_for(2s);
  testing::ChildProcess krc({bin + "/tools/krc/kr210-krc", "--port", std::to_string(port), "--fifo",
                             "90", "--json", "--log", (dir / "krc.log").string()},
                            (dir / "krc.out").string(), (dir / "krc.err").string());
  const auto ctl_status = ctl.wait(90s);
  const auto krc_status = krc.wait(10s);
  if (!krc_status) {
    krc.signal(SIGTERM);
    (void)krc.wait(5s);
  }
  ASSERT_TRUE(ctl_status.has_value()) << ctl.err();
  EXPECT_EQ(*ctl_status, 0) << ctl.err();
  const auto out = nlohmann::json::parse(ctl.out(), nullptr, false);
  ASSERT_FALSE(out.is_discarded()) << ctl.out() << ctl.err();
  const auto& run = out.at("runs").at(0);
  EXPECT_TRUE(run.at("failed_phase").is_null()) << run.dump();
  EXPECT_FALSE(run.at("refused").get<bool>());
  EXPECT_FALSE(run.at("placement_measured").get<bool>());  // no ground truth over RSI
  EXPECT_NE(ctl.err().find("gripper actions"), std::string::npos) << ctl.err();
  ASSERT_TRUE(krc_status.has_value()) << krc.err();
  EXPECT_EQ(*krc_status, 0) << krc.err();
  const auto k = nlohmann::json::parse(krc.out(), nullptr, false);
  ASSERT_FALSE(k.is_discarded()) << krc.out();
  EXPECT_EQ(k.at("stop"), "stop_requested") << krc.err();
  // The emulator's log holds every packet: at least one <Rob> sent and one <Sen> received.
  std::ifstream log(dir / "krc.log");
  std::string line;
  int tx = 0, rx = 0;
  while (std::getline(log, line)) {
    tx += line.find(" tx <Rob") != std::string::npos ? 1 : 0;
    rx += line.find(" rx <Sen") != std::string::npos ? 1 : 0;
  }
  EXPECT_GT(tx, 1000);
  EXPECT_GT(rx, 1000);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace kr210::rsi
