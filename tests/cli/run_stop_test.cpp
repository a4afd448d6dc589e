// Every signal is a controlled stop, and a closed output never ends a run early (issue 25): `run`
// with its stdout and stderr into `head -1` (gone after the first line) completes its move and its
// stop, exits 0 and writes complete telemetry; SIGHUP during a move is a controlled stop like
// SIGINT and SIGTERM (exit 0, the signal reported, the telemetry's last row at rest).
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {
namespace run_stop_test {  // this file's helpers (the tests build as one unity source)

using kr210::cli_test::csv_rows;
using kr210::cli_test::kr210ctl;
using kr210::cli_test::parse_json;

std::vector<std::string> cells_of(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) {
    cells.push_back(cell);
  }
  return cells;
}

// The header and the last row of a telemetry file.
std::pair<std::vector<std::string>, std::vector<std::string>> header_and_last(
    const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::string header;
  std::string last;
  std::getline(in, header);
  while (std::getline(in, line)) {
    last = line;
  }
  return {cells_of(header), cells_of(last)};
}

void expect_last_row_at_rest(const std::filesystem::path& telemetry) {
  const auto [header, last] = header_and_last(telemetry);
  ASSERT_EQ(last.size(), header.size()) << "a torn last row: " << telemetry;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i].rfind("qd_cmd_", 0) == 0 || header[i].rfind("qdd_cmd_", 0) == 0) {
      EXPECT_EQ(std::stod(last[i]), 0.0) << header[i] << " in the last row";
    }
  }
}

std::string slurp_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::string kMove =
    " run --backend loopback --clock realtime --speed 100 --joints 0.6 0 0 0 0 0 --repeat 1";

}  // namespace run_stop_test
using namespace run_stop_test;

TEST(Kr210ctlRunStop, OutputIntoHeadOneCompletesTheRunItsStopAndItsTelemetry) {
  const auto dir = kr210::cli_test::scratch_dir("run-head");
  const auto telemetry = dir / "t.csv";
  const auto status = dir / "status";
  // stdout and stderr both into head -1: every write after its first line meets a closed pipe.
  const std::string command = "( " + kr210ctl() + kMove + " --json --telemetry '" +
                              telemetry.string() + "' 2>&1; echo $? > '" + status.string() +
                              "' ) | head -1 > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0);
  // Never 141 (killed by SIGPIPE): the run goes on to its stop. Its exit status is 0, or 1 where
  // the closed pipe lost its JSON result (a result that cannot be written is a failure, as for
  // `> /dev/full`); which one depends on whether head had read the result before it exited.
  const std::string rc = slurp_file(status);
  EXPECT_TRUE(rc == "0\n" || rc == "1\n") << "run ended with " << rc << " (141: SIGPIPE)";
  const long rows = csv_rows(telemetry);
  EXPECT_GT(rows, 500) << "the move there and back at 1 kHz takes well over 0.5 s";
  expect_last_row_at_rest(telemetry);
  const auto [header, last] = header_and_last(telemetry);
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "q_cmd_1") {
      EXPECT_NEAR(std::stod(last[i]), 0.0, 1e-9) << "the move back did not complete";
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Kr210ctlRunStop, SighupDuringAMoveIsAControlledStop) {
  const auto dir = kr210::cli_test::scratch_dir("run-hup");
  const auto telemetry = dir / "t.csv";
  const auto out = dir / "out.json";
  const auto status = dir / "status";
  const std::string command = kr210ctl() + kMove + " --json --telemetry '" + telemetry.string() +
                              "' > '" + out.string() + "' 2>/dev/null & pid=$!; sleep 1.5; kill " +
                              "-HUP $pid; wait $pid; echo $? > '" + status.string() + "'";
  ASSERT_EQ(std::system(command.c_str()), 0);
  EXPECT_EQ(slurp_file(status), "0\n");
  kr210::cli_test::Output o;
  o.status = 0;
  o.out = slurp_file(out);
  const nlohmann::json j = parse_json(o);
  EXPECT_EQ(j.value("signal", 0), 1) << o.out;  // SIGHUP
  EXPECT_TRUE(j.value("at_rest", false)) << o.out;
  EXPECT_EQ(j.value("telemetry_rows", -1L), csv_rows(telemetry));
  expect_last_row_at_rest(telemetry);
  std::filesystem::remove_all(dir);
}

}  // namespace
