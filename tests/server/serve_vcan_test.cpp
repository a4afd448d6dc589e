// `kr210ctl serve --backend can` over a real vcan0 with the kr210-drives emulator (tools/vcan-tests
// runs it in the qemu guest): enabled and moved only through the API, then disabled, and every
// drive ends disabled by its own account.
#include "serve_process.hpp"

#include <gtest/gtest.h>

#include <map>

namespace kr210::server::test {
namespace {

std::string source(const std::string& relative) {
  return std::string(KR210_SOURCE_DIR) + "/" + relative;
}

std::string vcan_name() {
  const char* env = std::getenv("KR210_VCAN");
  return env != nullptr && *env != '\0' ? env : "vcan0";
}

TEST(ServeVcan, EnableAndOneMoveThroughTheApi) {
  if (std::string(KR210_DRIVES_EXE).empty()) {
    GTEST_SKIP() << "kr210-drives is not built (KR210_BUILD_EMULATOR_TOOL=OFF)";
  }
  const std::string dir = temp_dir("vcan");
  const std::string bus = source("tools/vm/can-vcan.yaml");
  Process drives({KR210_DRIVES_EXE, "--interface", vcan_name(), "--config", bus},
                 dir + "/drives.out", dir + "/drives.err");
  // The emulator announces its nodes once its socket is open.
  const auto ready_by = Clock::now() + 30s;
  while (Clock::now() < ready_by && drives.err().find("node(s) on") == std::string::npos) {
    ASSERT_TRUE(drives.running()) << drives.err();
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_NE(drives.err().find("node(s) on"), std::string::npos) << drives.err();

  Serve serve("vcan-serve", {"--backend", "can", "--controller",
                             source("tools/vm/controller-vcan.yaml"), "--can-config", bus});
  ASSERT_GT(serve.port(), 0) << serve.err();
  EXPECT_EQ(serve.status().at("backend"), "can");
  Response r = serve.post("/api/v1/enable");
  ASSERT_EQ(r.status, 200) << r.body << serve.err();
  Json s = serve.status();
  ASSERT_TRUE(s.at("enabled").get<bool>());
  ASSERT_EQ(s.at("safety"), "ok") << s.dump();

  // One PTP of every joint by 0.1 rad from where the drives are, at 20 %.
  Json target = Json::array();
  for (int j = 0; j < 6; ++j) {
    target.push_back(s.at("command").at("position").at(j).get<double>() +
                     (j % 2 == 0 ? 0.1 : -0.1));
  }
  r = serve.post("/api/v1/move", Json{{"type", "ptp"}, {"joints", target}, {"speed", 20}});
  ASSERT_EQ(r.status, 202) << r.body;
  const Json job = serve.wait_job(r.json().at("job").get<std::uint64_t>(), 180s);
  ASSERT_EQ(job.at("state"), "done") << job.dump() << "\n" << serve.err();
  for (int j = 0; j < 6; ++j) {
    // Measured by the drives' position feedback, not just commanded.
    EXPECT_NEAR(job.at("result").at("joints").at(j).get<double>(), target[j].get<double>(), 0.01)
        << "joint " << j + 1;
  }
  r = serve.post("/api/v1/disable");
  EXPECT_EQ(r.status, 200) << r.body;
  EXPECT_FALSE(serve.status().at("enabled").get<bool>());
  serve.process().signal(SIGTERM);
  ASSERT_EQ(serve.process().wait(60s), 0) << serve.err();

  drives.signal(SIGTERM);
  ASSERT_TRUE(drives.wait(20s).has_value());
  std::map<int, std::string> states;
  std::istringstream lines(drives.err());
  std::string line;
  while (std::getline(lines, line)) {
    int node = 0;
    char state[64] = {};
    if (std::sscanf(line.c_str(), "node %d: %63[^,],", &node, state) == 2) {
      states[node] = state;
    }
  }
  ASSERT_EQ(states.size(), 6U) << drives.err();
  for (const auto& [node, state] : states) {
    EXPECT_TRUE(state == "switch on disabled" || state == "ready to switch on")
        << "node " << node << " ended in '" << state << "'";
  }
}

}  // namespace
}  // namespace kr210::server::test
