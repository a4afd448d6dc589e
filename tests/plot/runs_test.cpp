// Tests of the runs of a telemetry file (tools/plot/telemetry_runs.hpp): the columns and the
// sidecar pick-place writes, and how `kr210ctl telemetry`, `plot` and `view` show each run's
// result; and of `kr210ctl telemetry`'s checks of every value.
#include "synthetic_telemetry.hpp"
#include "telemetry_runs.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;
namespace kt = kr210::telemetry;
using kr210::testing::make_synthetic_run;

const std::string kCtl = std::string(KR210_BINARY_DIR) + "/tools/kr210ctl";

class Dir {
 public:
  Dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("kr210_runs_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Dir() { fs::remove_all(path_); }
  Dir(const Dir&) = delete;
  Dir& operator=(const Dir&) = delete;
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

struct Ran {
  int status = -1;
  std::string out;   // stdout
  std::string both;  // stdout and stderr
};

Ran ctl(const Dir& dir, const std::string& args) {
  const std::string out = dir / "out.txt";
  const std::string err = dir / "err.txt";
  const int raw = std::system((kCtl + " " + args + " >" + out + " 2>" + err).c_str());
  Ran r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.both = r.out + slurp(err);
  return r;
}

const std::string& synthetic_csv() {
  static const std::string csv = [] {
    const auto robot = kr210::config::load_robot(kr210::config::default_robot_path());
    const auto scene = kr210::config::load_scene(kr210::config::default_scene_path());
    return make_synthetic_run(robot, scene, {}).csv;
  }();
  return csv;
}

/// The synthetic file with field `column` of data row `row` (1-based) replaced by `value`.
std::string with_cell(const std::string& column, int row, const std::string& value) {
  std::string csv = synthetic_csv();
  const auto header_end = csv.find('\n');
  const std::string header = csv.substr(0, header_end);  // the views point here
  const auto names = kr210::telemetry::detail::split_commas(header);
  std::size_t c = 0;
  while (c < names.size() && names[c] != column)
    ++c;
  EXPECT_LT(c, names.size()) << column;
  std::size_t at = header_end + 1;
  for (int r = 1; r < row; ++r)
    at = csv.find('\n', at) + 1;
  for (std::size_t k = 0; k < c; ++k)
    at = csv.find(',', at) + 1;
  const auto end = csv.find_first_of(",\n", at);
  csv.replace(at, end - at, value);
  return csv;
}

TEST(TelemetryCheck, NamesTheLineAndColumnOfANan) {
  Dir dir;
  std::ofstream(dir / "bad.csv") << with_cell("q_3", 4, "nan");
  const auto r = ctl(dir, "telemetry " + (dir / "bad.csv"));
  EXPECT_EQ(r.status, 1) << r.both;
  EXPECT_NE(r.out.find("bad.csv:5: column 'q_3': 'nan' is not a finite number"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("BROKEN"), std::string::npos);
}

TEST(TelemetryCheck, NamesTheLineAndColumnOfAWord) {
  Dir dir;
  std::ofstream(dir / "bad.csv") << with_cell("phase", 10, "abc");
  const auto r = ctl(dir, "telemetry --json " + (dir / "bad.csv"));
  EXPECT_EQ(r.status, 1) << r.both;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["bad_values"], 1);
  ASSERT_EQ(j["problems"].size(), 1u);
  EXPECT_NE(j["problems"][0].get<std::string>().find(":11: column 'phase': 'abc'"),
            std::string::npos)
      << j["problems"][0];
}

TEST(TelemetryCheck, NamesTheLineWhereTimeGoesBack) {
  Dir dir;
  std::ofstream(dir / "bad.csv") << with_cell("t_s", 20, "0.0005");
  const auto r = ctl(dir, "telemetry " + (dir / "bad.csv"));
  EXPECT_EQ(r.status, 1) << r.both;
  EXPECT_NE(r.out.find("bad.csv:21: column 't_s': "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("goes back in time"), std::string::npos) << r.out;
}

TEST(TelemetryCheck, AcceptsTheUntouchedFile) {
  Dir dir;
  std::ofstream(dir / "good.csv") << synthetic_csv();
  const auto r = ctl(dir, "telemetry " + (dir / "good.csv"));
  EXPECT_EQ(r.status, 0) << r.both;
  EXPECT_NE(r.out.find("meets the telemetry contract"), std::string::npos) << r.out;
}

/// Two synthetic runs merged as pick-place merges them, the second one failed, with the sidecar.
std::string write_two_runs(const Dir& dir, bool sidecar = true) {
  const std::string path = dir / "two.csv";
  std::ofstream out(path);
  double offset_t = 0.0;
  long long offset_cycle = 0;
  std::vector<kt::RunInfo> runs;
  for (int run = 1; run <= 2; ++run) {
    std::istringstream in(synthetic_csv());
    const auto result = run == 1 ? kt::RunResult::placed : kt::RunResult::failed;
    const auto span =
        kt::append_run_rows(in, "part", out, run == 1, offset_t, offset_cycle, 0.001, run, result);
    kt::RunInfo info;
    info.run = run;
    info.spawn = run;
    info.t_start_s = span.t_start_s;
    info.t_end_s = span.t_end_s;
    info.first_cycle = span.first_cycle;
    info.last_cycle = span.last_cycle;
    info.result = result;
    if (run == 2) {
      info.reason = "the gripper lost the object";
      info.failed_phase = "lift";
    }
    runs.push_back(info);
  }
  out.close();
  if (sidecar)
    kt::write_runs(kt::runs_path(path), "two.csv", runs);
  return path;
}

TEST(TelemetryRuns, MergedRowsCarryTheRunAndItsResultAndTimeContinues) {
  Dir dir;
  const auto path = write_two_runs(dir);
  const auto table = kt::read(path);
  const auto& run = table.column("run");
  const auto& result = table.column("run_result");
  const auto& t = table.column("t_s");
  const std::size_t half = table.rows() / 2;
  EXPECT_EQ(run.front(), 1);
  EXPECT_EQ(result.front(), 0);
  EXPECT_EQ(run.back(), 2);
  EXPECT_EQ(result.back(), 1);
  EXPECT_EQ(run[half - 1], 1);
  EXPECT_EQ(run[half], 2);
  EXPECT_NEAR(t[half] - t[half - 1], 0.001, 1e-9);
  EXPECT_EQ(kt::runs_path(path), dir / "two.runs.json");
  const auto runs = kt::runs_of(table, path);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[1].summary(), "FAILED in lift: the gripper lost the object");
  EXPECT_DOUBLE_EQ(runs[1].t_start_s, t[half]);
  // Without the sidecar the columns still give the runs and results, without reasons.
  fs::remove(kt::runs_path(path));
  const auto bare = kt::runs_of(table, path);
  ASSERT_EQ(bare.size(), 2u);
  EXPECT_EQ(bare[1].result, kt::RunResult::failed);
  EXPECT_DOUBLE_EQ(bare[1].t_start_s, t[half]);
  EXPECT_EQ(bare[1].summary(), "FAILED");
}

TEST(TelemetryRuns, TelemetryCommandListsEveryRunWithItsResult) {
  Dir dir;
  const auto path = write_two_runs(dir);
  const auto r = ctl(dir, "telemetry " + path);
  EXPECT_EQ(r.status, 0) << r.both;
  EXPECT_NE(r.out.find("runs 2, 1 placed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("run 2  t "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("FAILED in lift: the gripper lost the object"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(ctl(dir, "telemetry --json " + path).out);
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["result"], "placed");
  EXPECT_EQ(j["runs"][1]["reason"], "the gripper lost the object");
}

TEST(TelemetryRuns, TelemetryCommandRejectsASidecarThatDisagreesWithTheRows) {
  Dir dir;
  const auto path = write_two_runs(dir);
  auto doc = nlohmann::json::parse(slurp(kt::runs_path(path)));
  doc["runs"][1]["result"] = "placed";
  std::ofstream(kt::runs_path(path)) << doc.dump();
  const auto r = ctl(dir, "telemetry " + path);
  EXPECT_EQ(r.status, 1) << r.both;
  EXPECT_NE(r.out.find("run 2 disagrees with the rows"), std::string::npos) << r.out;
}

TEST(TelemetryRuns, PlotMarksEachRunAndWritesItsResult) {
  Dir dir;
  const auto path = write_two_runs(dir);
  const auto r = ctl(dir, "plot " + path + " --no-render --data-out " + (dir / "data"));
  ASSERT_EQ(r.status, 0) << r.both;
  const auto table = kt::read(path);
  const auto runs = kt::runs_of(table, path);
  const auto gp = slurp(dir / "data/plot.gp");
  char arrow[96];
  std::snprintf(arrow, sizeof arrow, "set arrow 1 from first %.9g, graph 0", runs[1].t_start_s);
  EXPECT_NE(gp.find(arrow), std::string::npos) << gp;
  EXPECT_EQ(gp.find("set arrow 2 "), std::string::npos);  // one boundary between two runs
  EXPECT_NE(gp.find("'1: placed'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("'2: FAILED in lift: the gripper lost the object'"), std::string::npos) << gp;
  const auto dat = slurp(dir / "data/runs.dat");
  EXPECT_NE(dat.find("\n2 "), std::string::npos) << dat;
}

TEST(PlotLegend, EveryPanelHasAKeyAndAFileWithLatenciesHasItsPanel) {
  Dir dir;
  std::ofstream(dir / "run.csv") << synthetic_csv();
  ASSERT_EQ(ctl(dir, "plot " + (dir / "run.csv") + " --no-render --data-out " + (dir / "d")).status,
            0);
  const auto gp = slurp(dir / "d/plot.gp");
  // The key is on for every joint panel: set before the first, unset only after the last (for
  // the phase timeline and the histograms, whose one series needs none).
  const auto last_joint_plot = gp.rfind("t 'q_cmd - q'");
  ASSERT_NE(last_joint_plot, std::string::npos);
  EXPECT_LT(gp.find("set key "), gp.find("\nplot "));
  EXPECT_GT(gp.find("unset key"), last_joint_plot);
  EXPECT_NE(gp.find("t 'measured'"), std::string::npos);
  EXPECT_NE(gp.find("latency.dat"), std::string::npos);
}

TEST(PlotLegend, AStepRunWithoutWakeUpsHasNoLatencyPanel) {
  Dir dir;
  // A stepped clock: every wake-up latency 0.
  std::istringstream in(synthetic_csv());
  std::ofstream out(dir / "stepped.csv");
  std::string line;
  std::getline(in, line);
  out << line << '\n';
  const auto names = kr210::telemetry::detail::split_commas(line);
  std::size_t c = 0;
  while (names[c] != "wakeup_latency_us")
    ++c;
  while (std::getline(in, line)) {
    auto fields = kr210::telemetry::detail::split_commas(line);
    std::string row;
    // Appended piece by piece: GCC 12 at -O3 reports a false -Wrestrict (PR 105329) for
    // "literal" + std::string&&.
    for (std::size_t k = 0; k < fields.size(); ++k) {
      row += k ? "," : "";
      row += k == c ? std::string("0") : std::string(fields[k]);
    }
    out << row << '\n';
  }
  out.close();
  ASSERT_EQ(
      ctl(dir, "plot " + (dir / "stepped.csv") + " --no-render --data-out " + (dir / "d")).status,
      0);
  const auto gp = slurp(dir / "d/plot.gp");
  EXPECT_EQ(gp.find("latency.dat"), std::string::npos) << "a latency panel for a stepped run";
  EXPECT_NE(gp.find("compute.dat"), std::string::npos);
  EXPECT_NE(gp.find("set size 0.75,"), std::string::npos);  // the phase panel takes its place
}

TEST(TelemetryRuns, ViewEmbedsEachRunWithItsSummary) {
  Dir dir;
  const auto path = write_two_runs(dir);
  std::ofstream(dir / "page.html") << "<html><!--KR210_DATA--></html>";
  const auto r =
      ctl(dir, "view " + path + " --page " + (dir / "page.html") + " --out " + (dir / "o.html"));
  ASSERT_EQ(r.status, 0) << r.both;
  const auto html = slurp(dir / "o.html");
  const std::string open = "type=\"application/json\">";
  const auto begin = html.find(open) + open.size();
  const auto data = nlohmann::json::parse(html.substr(begin, html.find("</script>") - begin));
  ASSERT_EQ(data["runs"].size(), 2u);
  EXPECT_EQ(data["runs"][0]["result"], "placed");
  EXPECT_EQ(data["runs"][1]["summary"], "FAILED in lift: the gripper lost the object");
  EXPECT_EQ(data["runs"][1]["run"], 2);
}

}  // namespace
