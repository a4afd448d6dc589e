// What run, pick-place and jitter do with their output: no telemetry file unless asked, a short
// summary, a telemetry write error fails the run, cycles = telemetry rows, the timeout scales
// with the speed override, and jitter reports the scheduling it was granted.
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

namespace {

using kr210::cli_test::csv_rows;
using kr210::cli_test::Output;
using kr210::cli_test::parse_json;
using kr210::cli_test::run_split;
using nlohmann::json;

long count_lines(const std::string& text) {
  return static_cast<long>(std::count(text.begin(), text.end(), '\n'));
}

// run used to write a 1.9 MB telemetry.csv into the working directory and print a 150-line
// histogram for a 3 s move.
TEST(Kr210ctlRunSim, NoTelemetryFileByDefaultAndAShortSummary) {
  const auto dir = kr210::cli_test::scratch_dir("run-default");
  // --stepped, the old spelling, so that the old code fails here on the file, not the flag.
  const Output r = run_split("run --stepped", "cd '" + dir.string() + "' && ");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(std::filesystem::is_empty(dir)) << "run wrote into the working directory";
  EXPECT_LE(count_lines(r.out), 6) << r.out;
  EXPECT_NE(r.out.find("run: cycles 3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("telemetry_rows 0"), std::string::npos) << r.out;

  const Output full = run_split("run --clock stepped --histogram", "cd '" + dir.string() + "' && ");
  ASSERT_EQ(full.status, 0);
  EXPECT_NE(full.out.find("histogram [us]"), std::string::npos) << full.out;

  const auto file = dir / "t.csv";
  const Output with = run_split("run --clock stepped --json --telemetry '" + file.string() + "'");
  ASSERT_EQ(with.status, 0) << with.err;
  json j = parse_json(with);
  EXPECT_EQ(j["telemetry"], file.string());
  EXPECT_EQ(j["telemetry_rows"].get<long>(), csv_rows(file));
  EXPECT_EQ(j["cycles"].get<long>(), csv_rows(file));
  std::filesystem::remove_all(dir);
}

// run --stepped --telemetry /dev/full --json used to exit 0 reporting 3300 rows written.
TEST(Kr210ctlRunSim, TelemetryWriteErrorFailsTheRun) {
  if (!std::filesystem::exists("/dev/full")) {
    GTEST_SKIP() << "no /dev/full";
  }
  const Output r = run_split("run --stepped --telemetry /dev/full --json");
  EXPECT_EQ(r.status, 1) << r.err;
  json j = parse_json(r);
  ASSERT_TRUE(j["telemetry_error"].is_string()) << r.out;
  EXPECT_NE(j["telemetry_error"].get<std::string>().find("No space left on device"),
            std::string::npos);
  EXPECT_EQ(j["telemetry_rows"], 0);
  EXPECT_NE(r.err.find("/dev/full"), std::string::npos) << r.err;

  const Output pick = run_split(
      "pick-place --backend loopback --spawn 1 --telemetry /dev/full "
      "--json");
  EXPECT_EQ(pick.status, 1) << pick.err;
  json p = parse_json(pick);
  // Each run goes to FILE.part first and is merged into FILE: the merge is what fails here.
  EXPECT_TRUE(p["telemetry_error"].is_string() || p["runs"][0]["telemetry_error"].is_string())
      << pick.out;

  // A path that cannot be opened is bad input, found before any backend comes up.
  const Output bad = run_split("run --stepped --telemetry /nonexistent-dir/t.csv");
  EXPECT_EQ(bad.status, 2) << bad.err;
  EXPECT_NE(bad.err.find("--telemetry /nonexistent-dir/t.csv"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.err.find("sim: "), std::string::npos) << bad.err;
}

// pick-place's "cycles" used to be 1 to 4 short of the telemetry rows of its run: the cycles of
// the controlled stop in shutdown() were not counted.
TEST(Kr210ctlPickPlaceSim, CyclesEqualTelemetryRows) {
  const auto dir = kr210::cli_test::scratch_dir("pick-place-rows");
  const auto one = dir / "one.csv";
  const Output r = run_split("pick-place --target 1 --json --telemetry '" + one.string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(parse_json(r)["runs"][0]["cycles"].get<long>(), csv_rows(one));

  // Nine runs merged into one file, on the loopback and in real time on the loopback too.
  for (const std::string setup : {"--backend loopback",
                                  "--backend loopback --clock realtime "
                                  "--target-xyz 2.6 0.9 0.911"}) {
    const auto merged = dir / "merged.csv";
    const Output all =
        run_split("pick-place " + setup + " --json --telemetry '" + merged.string() + "'");
    ASSERT_EQ(all.status, 0) << setup << all.err;
    long cycles = 0;
    json result = parse_json(all);
    for (const json& run : result["runs"]) {
      cycles += run["cycles"].get<long>();
    }
    EXPECT_EQ(cycles, csv_rows(merged)) << setup;
  }
  std::filesystem::remove_all(dir);
}

// pick-place --speed 10 used to report FAILED ("did not end within 60 s") with the cylinder in
// the bin: the timeout is for 100 % and scales with the override.
TEST(Kr210ctlPickPlaceSim, TimeoutScalesWithTheSpeedOverride) {
  const Output r = run_split("pick-place --target 1 --speed 10 --json");
  EXPECT_EQ(r.status, 0) << r.err;
  json run = parse_json(r)["runs"][0];
  EXPECT_TRUE(run["placed"].get<bool>()) << r.out;
  EXPECT_GT(run["cycle_time_s"].get<double>(), 60.0);
  EXPECT_TRUE(run["reason"].is_null()) << r.out;
}

// jitter used to print "SCHED_FIFO 80" and "priority":80 when SCHED_FIFO was refused. Without
// CAP_SYS_NICE and with RLIMIT_RTPRIO 0 it is refused, also for root.
TEST(Kr210ctlJitterTiming, ReportsTheSchedulingItWasGranted) {
  const std::string refuse =
      "ulimit -r 0 2>/dev/null; setpriv --inh-caps=-sys_nice --bounding-set=-sys_nice ";
  if (std::system("command -v setpriv >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "no setpriv to drop CAP_SYS_NICE";
  }
  const Output r = run_split("jitter --duration 0.2 --priority 80 --json", refuse);
  ASSERT_EQ(r.status, 0) << r.err;
  json j = parse_json(r);
  EXPECT_EQ(j["policy"], "SCHED_OTHER") << r.out;
  EXPECT_EQ(j["priority"], 0);
  EXPECT_EQ(j["priority_requested"], 80);
  EXPECT_FALSE(j["sched_fifo_granted"].get<bool>());
  bool fifo_step_refused = false;
  for (const json& step : j["realtime_setup"]) {
    if (step["step"] == "SCHED_FIFO") {
      fifo_step_refused = !step["granted"].get<bool>();
    }
  }
  EXPECT_TRUE(fifo_step_refused) << r.out;

  const Output text = run_split("jitter --duration 0.2 --priority 80", refuse);
  ASSERT_EQ(text.status, 0);
  EXPECT_EQ(text.out.find("SCHED_FIFO 80,"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("SCHED_OTHER 0 (SCHED_FIFO was requested and refused)"),
            std::string::npos)
      << text.out;

  // Where it is granted, the granted priority is the one asked for.
  const Output asked = run_split("jitter --duration 0.2 --priority 20 --json");
  ASSERT_EQ(asked.status, 0);
  json a = parse_json(asked);
  if (a["sched_fifo_granted"].get<bool>()) {
    EXPECT_EQ(a["policy"], "SCHED_FIFO");
    EXPECT_EQ(a["priority"], 20);
  } else {
    EXPECT_EQ(a["priority"], 0);
  }
}

}  // namespace
