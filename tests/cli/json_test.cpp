// Every command that has --json, parsed with nlohmann-json as a script would: stdout is one JSON
// document in every backend and clock (logs on stderr), the README's keys are there, and the
// values are the right ones.
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace {

using kr210::cli_test::Output;
using kr210::cli_test::parse_json;
using kr210::cli_test::run_split;
using nlohmann::json;

TEST(Kr210ctlJson, FkAndIk) {
  const Output fk = run_split("fk 0 0 0 0 0 0 --json");
  ASSERT_EQ(fk.status, 0) << fk.err;
  json f = parse_json(fk);
  EXPECT_NEAR(f["position"][0].get<double>(), 2.153, 1e-9);
  EXPECT_NEAR(f["position"][2].get<double>(), 1.946, 1e-9);
  EXPECT_EQ(f["rpy"].size(), 3u);
  EXPECT_NEAR(f["quaternion"][3].get<double>(), 1.0, 1e-12);

  const Output ik = run_split("ik 2.153 0 1.946 0 0 0 --json");
  ASSERT_EQ(ik.status, 0) << ik.err;
  json i = parse_json(ik);
  EXPECT_EQ(i["status"], "ok");
  ASSERT_TRUE(i["best"].is_number_integer()) << ik.out;
  json& best = i["solutions"][i["best"].get<std::size_t>()];
  EXPECT_TRUE(best["within_limits"].get<bool>());
  EXPECT_TRUE(best["singular"].is_boolean());
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(best["q"][j].get<double>(), 0.0, 1e-6) << ik.out;
  }
  json out_of_reach = parse_json(run_split("ik 10 0 1 0 0 0 --json"));
  EXPECT_EQ(out_of_reach["status"], "unreachable");
  EXPECT_TRUE(out_of_reach["best"].is_null());
}

// pick-place in every backend and clock: --clock realtime and --backend loopback used to print
// spdlog lines on stdout before the JSON.
TEST(Kr210ctlJson, PickPlaceEveryBackendAndClock) {
  for (const std::string setup :
       {"--backend loopback --clock stepped", "--backend loopback --clock realtime"}) {
    const Output r = run_split("pick-place " + setup + " --spawn 2 --json");
    ASSERT_EQ(r.status, 0) << setup << r.err;
    json j = parse_json(r);
    ASSERT_EQ(j["runs"].size(), 1u) << setup;
    json& run = j["runs"][0];
    EXPECT_FALSE(run["placement_measured"].get<bool>());
    EXPECT_FALSE(run["placed"].get<bool>());
    EXPECT_EQ(run["spawn"], 2);
    EXPECT_EQ(run["route"], "direct");
    EXPECT_GT(run["cycles"].get<long>(), 1000);
    EXPECT_EQ(run["overruns"].is_number_unsigned(), true);
    for (const char* key : {"target", "reason", "cycle_time_s", "object_final",
                            "max_following_error_rad", "refused", "failed_phase", "phases"}) {
      EXPECT_TRUE(run.contains(key)) << key;
    }
    EXPECT_NE(r.err.find("loopback: active"), std::string::npos) << setup;  // logs: stderr
  }
}

TEST(Kr210ctlJsonSim, PickPlaceSimStepped) {
  const Output r = run_split("pick-place --target 1 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  json j = parse_json(r);
  json& run = j["runs"][0];
  EXPECT_TRUE(run["placed"].get<bool>());
  EXPECT_TRUE(run["reason"].is_null());
  EXPECT_GT(run["cycle_time_s"].get<double>(), 5.0);
  EXPECT_LT(run["cycle_time_s"].get<double>(), 10.0);
  EXPECT_EQ(run["object_final"].size(), 3u);
  EXPECT_EQ(run["phases"][0]["phase"], "to_pregrasp");
  EXPECT_EQ(j["speed_percent"], 100.0);
}

TEST(Kr210ctlJson, RunEveryClock) {
  for (const std::string clock : {"stepped", "realtime"}) {
    const Output r = run_split("run --backend loopback --clock " + clock +
                               " --joints 0.2 0 0 0 0 0 --speed 100 --json");
    ASSERT_EQ(r.status, 0) << clock << r.err;
    json j = parse_json(r);
    EXPECT_EQ(j["clock"], clock);
    EXPECT_EQ(j["fault"], "none");
    EXPECT_TRUE(j["at_rest"].get<bool>());
    EXPECT_EQ(j["signal"], 0);
    EXPECT_EQ(j["telemetry_rows"], 0);  // no --telemetry, no file
    EXPECT_TRUE(j["telemetry"].is_null());
    EXPECT_EQ(j["cycles"], j["stats"]["cycles"]);
    EXPECT_TRUE(j["stats"]["wakeup_latency_us"].contains("p999"));
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(j["q_cmd"][i].get<double>(), 0.0, 1e-9);  // back where it started
    }
  }
}

TEST(Kr210ctlJson, Jitter) {
  const Output r = run_split("jitter --duration 0.3 --rate 500 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  json j = parse_json(r);
  EXPECT_GT(j["cycles"].get<long>(), 50);
  EXPECT_EQ(j["rate_hz"], 500.0);
  for (const char* key : {"min", "p50", "p99", "p999", "max"}) {
    EXPECT_TRUE(j["wakeup_latency_us"][key].is_number()) << key;
    EXPECT_TRUE(j["compute_us"][key].is_number()) << key;
  }
  EXPECT_EQ(j["priority_requested"], 80);
  EXPECT_EQ(j["fault"], "none");
}

// A '"' in the path used to make busload --json invalid.
TEST(Kr210ctlJson, BusloadWithAQuoteInThePath) {
  const auto dir = kr210::cli_test::scratch_dir("busload");
  const auto path = dir / "my \"bus\".yaml";
  std::filesystem::copy_file(std::string(KR210_SOURCE_DIR) + "/config/can.yaml", path);
  const Output r = run_split("busload --json --can-config '" + path.string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  json j = parse_json(r);
  EXPECT_EQ(j["config"], path.string());
  EXPECT_EQ(j["fd"], false);
  EXPECT_EQ(j["rate_hz"], 250.0);
  EXPECT_EQ(j["nominal_bitrate"], 1000000);
  // The same figure as the text output prints.
  const Output text = run_split("busload --can-config '" + path.string() + "'");
  EXPECT_NE(
      text.out.find("frames per cycle: " + std::to_string(j["frames_per_cycle"].get<int>()) + " ("),
      std::string::npos)
      << text.out;
  EXPECT_GE(j["frames_per_cycle"].get<int>(), 13);  // at least SYNC + 6 RPDOs + 6 TPDOs
  long frames = 0;
  for (const json& f : j["frames"]) {
    frames += f["count"].get<long>();
  }
  EXPECT_EQ(frames, j["frames_per_cycle"].get<long>());
  EXPECT_TRUE(j["fits"].get<bool>());
  EXPECT_NEAR(j["load_percent"].get<double>(),
              100.0 * j["bus_time_per_cycle_us"].get<double>() / j["cycle_period_us"].get<double>(),
              1e-9);
  std::filesystem::remove_all(dir);
}

// An error with --json is still JSON on stdout.
TEST(Kr210ctlJson, ErrorsAreJsonToo) {
  for (const std::string arguments : {"fk 0 0 0 0 0 nan --json", "ik 2153 0 1946 0 0 0 --json",
                                      "busload --json --can-config /nonexistent/can.yaml",
                                      "run --backend loopback --joints 9 0 0 0 0 0 --json"}) {
    const Output r = run_split(arguments);
    EXPECT_EQ(r.status, 2) << arguments;
    json j = parse_json(r);
    EXPECT_EQ(j["exit_status"], 2) << arguments;
    EXPECT_TRUE(j["error"].is_string()) << arguments;
  }
}

}  // namespace
