// Tests of `kr210ctl plot` and `kr210ctl view` on the data they hand to gnuplot and to the page:
// the checks read the .dat files and the embedded JSON, not the picture.
#include "shipped_config.hpp"
#include "synthetic_telemetry.hpp"
#include "telemetry_csv.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

namespace fs = std::filesystem;
using kr210::testing::make_synthetic_run;
using kr210::testing::SyntheticOptions;

const std::string kKr210ctl = std::string(KR210_BINARY_DIR) + "/tools/kr210ctl";

/// A fresh folder per test, removed at the end.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() / ("kr210_plot_" + std::string(info->test_suite_name()) +
                                         "_" + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

struct Result {
  int status = -1;
  std::string output;  // stdout and stderr
};

/// Runs kr210ctl with `args` (a shell word list; our paths have no spaces or quotes).
Result kr210ctl(const std::string& args, const fs::path& log) {
  const std::string command = kKr210ctl + " " + args + " >" + log.string() + " 2>&1";
  const int raw = std::system(command.c_str());
  Result result;
  result.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  result.output = text.str();
  return result;
}

/// Rows of numbers of a .dat file (comments skipped).
std::vector<std::vector<double>> read_dat(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#')
      continue;
    std::istringstream fields(line);
    std::vector<double> row;
    double value = 0.0;
    while (fields >> value)
      row.push_back(value);
    rows.push_back(row);
  }
  return rows;
}

fs::path write_synthetic(const TempDir& dir, const SyntheticOptions& options,
                         const std::string& name = "run.csv") {
  const auto run = make_synthetic_run(robot(), scene(), options);
  const auto path = dir / name;
  std::ofstream(path) << run.csv;
  return path;
}

struct Violation {
  int joint = 0;
  const char* which = "";
  double speed_rad_s = 0.0;
  double limit_rad_s = 0.0;
};

/// Every joint whose plotted velocity leaves its plotted limit lines: the commanded velocity by
/// more than the 9-digit printing, the measured one by more than `measured_tolerance` (a fraction
/// of the limit, for servo overshoot). Reads only what gnuplot is given: limits.dat and
/// joint_<j>.dat.
std::vector<Violation> velocity_violations(const fs::path& data_dir,
                                           double measured_tolerance = 0.0) {
  std::vector<Violation> violations;
  const auto limits = read_dat(data_dir / "limits.dat");
  EXPECT_FALSE(limits.empty());
  for (const auto& row : limits) {
    const int joint = static_cast<int>(row.at(0));
    const double limit = row.at(3);
    const auto data = read_dat(data_dir / ("joint_" + std::to_string(joint) + ".dat"));
    EXPECT_FALSE(data.empty());
    double commanded = 0.0;
    double measured = 0.0;
    for (const auto& r : data) {
      commanded = std::max(commanded, std::abs(r.at(3)));
      measured = std::max(measured, std::abs(r.at(4)));
    }
    std::printf("joint %d: peak |qd_cmd| %.6f, |qd| %.6f, limit %.6f rad/s (%.3f%%, %.3f%%)\n",
                joint, commanded, measured, limit, 100.0 * commanded / limit,
                100.0 * measured / limit);
    if (commanded > limit * (1.0 + 1e-8))
      violations.push_back({joint, "commanded", commanded, limit});
    if (measured > limit * (1.0 + measured_tolerance))
      violations.push_back({joint, "measured", measured, limit});
  }
  return violations;
}

std::string describe(const std::vector<Violation>& violations) {
  std::string text;
  for (const auto& v : violations)
    text += "joint " + std::to_string(v.joint) + " " + v.which + ": " +
            std::to_string(v.speed_rad_s) + " rad/s > " + std::to_string(v.limit_rad_s) + "\n";
  return text;
}

TEST(PlotData, PlottedVelocitiesStayWithinTheLimitLinesOfTheConfig) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto r = kr210ctl("plot " + csv.string() + " -o " + (dir / "run.png").string() +
                              " --data-out " + (dir / "data").string(),
                          dir / "log");
  ASSERT_EQ(r.status, 0) << r.output;
  // The picture exists and is a PNG.
  std::ifstream png(dir / "run.png", std::ios::binary);
  char magic[4] = {};
  png.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  // The limit lines are the robot config's.
  const auto limits = read_dat(dir / "data" / "limits.dat");
  ASSERT_EQ(limits.size(), 6u);
  const auto& model = robot().model.limits;
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(limits[static_cast<std::size_t>(j)][0], j + 1);
    EXPECT_NEAR(limits[static_cast<std::size_t>(j)][1], model.lower_rad[j], 1e-8);
    EXPECT_NEAR(limits[static_cast<std::size_t>(j)][2], model.upper_rad[j], 1e-8);
    EXPECT_NEAR(limits[static_cast<std::size_t>(j)][3], model.velocity_rad_s[j], 1e-8);
    EXPECT_NEAR(limits[static_cast<std::size_t>(j)][4], model.acceleration_rad_s2[j], 1e-8);
  }
  const auto violations = velocity_violations(dir / "data");
  EXPECT_TRUE(violations.empty()) << describe(violations);
}

TEST(PlotData, TheVelocityCheckCatchesARunThatBreaksTheLimits) {
  TempDir dir;
  SyntheticOptions options;
  options.overspeed = 1.6;  // 0.8 of the limit times 1.6
  const auto csv = write_synthetic(dir, options);
  const auto r = kr210ctl(
      "plot " + csv.string() + " --no-render --data-out " + (dir / "data").string(), dir / "log");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto violations = velocity_violations(dir / "data");
  EXPECT_FALSE(violations.empty());
}

TEST(PlotData, ThinnedCurvesKeepEveryExtremeOfTheTelemetry) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto table = kr210::telemetry::read(csv.string());
  // 50 buckets for ~8000 rows: the curves are thinned a lot.
  const auto r = kr210ctl(
      "plot " + csv.string() + " --no-render --points 50 --data-out " + (dir / "data").string(),
      dir / "log");
  ASSERT_EQ(r.status, 0) << r.output;
  const char* groups[] = {"q_cmd", "q", "qd_cmd", "qd", "qdd_cmd"};
  for (int j = 1; j <= 6; ++j) {
    const auto data = read_dat(dir / "data" / ("joint_" + std::to_string(j) + ".dat"));
    ASSERT_LT(data.size(), table.rows() / 10) << "joint " << j << " was not thinned";
    for (int c = 0; c < 5; ++c) {
      const auto& column = table.joint(groups[c], j);
      const auto [lo, hi] = std::minmax_element(column.begin(), column.end());
      double plotted_lo = 1e300;
      double plotted_hi = -1e300;
      for (const auto& row : data) {
        plotted_lo = std::min(plotted_lo, row.at(static_cast<std::size_t>(c + 1)));
        plotted_hi = std::max(plotted_hi, row.at(static_cast<std::size_t>(c + 1)));
      }
      const double tolerance = 1e-8 * std::max(1.0, std::abs(*hi) + std::abs(*lo));
      EXPECT_NEAR(plotted_lo, *lo, tolerance) << groups[c] << "_" << j;
      EXPECT_NEAR(plotted_hi, *hi, tolerance) << groups[c] << "_" << j;
    }
    // Times stay in order, first and last row kept.
    EXPECT_DOUBLE_EQ(data.front()[0], table.column("t_s").front());
    EXPECT_DOUBLE_EQ(data.back()[0], table.column("t_s").back());
    for (std::size_t i = 1; i < data.size(); ++i)
      ASSERT_LT(data[i - 1][0], data[i][0]);
  }
}

TEST(PlotData, JointsOptionPlotsOnlyThoseJoints) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto r = kr210ctl(
      "plot " + csv.string() + " --joints 5,2 --no-render --data-out " + (dir / "data").string(),
      dir / "log");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "data" / "joint_2.dat"));
  EXPECT_TRUE(fs::exists(dir / "data" / "joint_5.dat"));
  for (const int j : {1, 3, 4, 6})
    EXPECT_FALSE(fs::exists(dir / "data" / ("joint_" + std::to_string(j) + ".dat")));
  const auto limits = read_dat(dir / "data" / "limits.dat");
  ASSERT_EQ(limits.size(), 2u);
  EXPECT_EQ(limits[0][0], 2);
  EXPECT_EQ(limits[1][0], 5);
}

TEST(PlotData, LatencyHistogramCountsEveryCycleOnce) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto table = kr210::telemetry::read(csv.string());
  const auto r = kr210ctl(
      "plot " + csv.string() + " --no-render --data-out " + (dir / "data").string(), dir / "log");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto& latency = table.column("wakeup_latency_us");
  for (const char* file : {"latency.dat", "compute.dat"}) {
    const auto bins = read_dat(dir / "data" / file);
    ASSERT_FALSE(bins.empty());
    double total = 0.0;
    for (const auto& b : bins) {
      EXPECT_LT(b[0], b[1]);
      EXPECT_GT(b[2], 0.0);
      total += b[2];
    }
    EXPECT_EQ(total, static_cast<double>(table.rows())) << file;
  }
  const auto bins = read_dat(dir / "data" / "latency.dat");
  const double max = *std::max_element(latency.begin(), latency.end());
  const double min = *std::min_element(latency.begin(), latency.end());
  EXPECT_LE(bins.front()[0], min);
  EXPECT_GT(bins.back()[1], max);
}

TEST(PlotData, WritesSvgWhenAskedTo) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto r = kr210ctl("plot " + csv.string() + " --joints 1 -o " + (dir / "run.svg").string(),
                          dir / "log");
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(dir / "run.svg");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("<svg"), std::string::npos);
  // The default data folder sits beside the picture.
  EXPECT_TRUE(fs::exists(dir / "run_data" / "joint_1.dat"));
  EXPECT_TRUE(fs::exists(dir / "run_data" / "plot.gp"));
}

TEST(PlotCli, RejectsAFileWithoutTheContractColumns) {
  TempDir dir;
  const auto run = make_synthetic_run(robot(), scene(), {});
  std::string csv = run.csv;
  const auto at = csv.find(",obj_qw");
  ASSERT_NE(at, std::string::npos);
  csv.replace(at, 7, ",obj_qq");
  std::ofstream(dir / "bad.csv") << csv;
  const auto r = kr210ctl("plot " + (dir / "bad.csv").string() + " --no-render", dir / "log");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("obj_qw"), std::string::npos) << r.output;
}

TEST(PlotCli, NamesTheLineOfABadNumber) {
  TempDir dir;
  const auto run = make_synthetic_run(robot(), scene(), {});
  std::string csv = run.csv;
  // Break the first field of the third data row (line 4 of the file).
  std::size_t at = 0;
  for (int line = 0; line < 3; ++line)
    at = csv.find('\n', at) + 1;
  csv.replace(at, csv.find(',', at) - at, "abc");
  std::ofstream(dir / "bad.csv") << csv;
  const auto r = kr210ctl("plot " + (dir / "bad.csv").string() + " --no-render", dir / "log");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("bad.csv:4: column 't_s': 'abc'"), std::string::npos) << r.output;
}

TEST(PlotCli, RejectsAnUnknownPictureFormat) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto r = kr210ctl("plot " + csv.string() + " -o " + (dir / "x.jpg").string(), dir / "log");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find(".png or .svg"), std::string::npos) << r.output;
}

/// The JSON that `kr210ctl view --out` embeds, through a stand-in page that is only the marker.
YAML::Node view_data(const TempDir& dir, const fs::path& csv, const std::string& extra = "") {
  std::ofstream(dir / "page.html") << "<html><!--KR210_DATA--></html>";
  const auto r = kr210ctl("view " + csv.string() + " --page " + (dir / "page.html").string() +
                              " --out " + (dir / "out.html").string() + " " + extra,
                          dir / "log");
  EXPECT_EQ(r.status, 0) << r.output;
  std::ifstream in(dir / "out.html");
  std::stringstream text;
  text << in.rdbuf();
  const std::string html = text.str();
  const std::string open = "<script id=\"kr210-data\" type=\"application/json\">";
  const auto begin = html.find(open);
  const auto end = html.find("</script>", begin);
  EXPECT_NE(begin, std::string::npos);
  EXPECT_EQ(html.rfind("<html>", 0), 0u);
  EXPECT_NE(html.find("</html>", end), std::string::npos);
  // JSON is YAML: yaml-cpp reads it.
  return YAML::Load(html.substr(begin + open.size(), end - begin - open.size()));
}

TEST(ViewData, EmbedsTheRobotAndSceneGeometryOfTheConfigs) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto data = view_data(dir, csv);
  const auto joints = data["robot"]["joints"];
  ASSERT_EQ(joints.size(), 6u);
  for (std::size_t k = 0; k < 6; ++k) {
    const auto& urdf = robot().urdf_joints[k];
    EXPECT_EQ(joints[k]["name"].as<std::string>(), urdf.name);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(joints[k]["origin"][c].as<double>(), urdf.origin_m[c], 1e-6);
      EXPECT_NEAR(joints[k]["axis"][c].as<double>(), urdf.axis[c], 1e-6);
    }
  }
  EXPECT_NEAR(data["robot"]["gripper_joint"]["origin"][0].as<double>(),
              robot().urdf_joints[6].origin_m.x(), 1e-6);
  const auto boxes = scene().shelf.boxes();
  ASSERT_EQ(data["scene"]["shelf"]["boxes"].size(), boxes.size());
  for (std::size_t b = 0; b < boxes.size(); ++b)
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(data["scene"]["shelf"]["boxes"][b]["center"][c].as<double>(),
                  boxes[b].center_m[c], 1e-6);
      EXPECT_NEAR(data["scene"]["shelf"]["boxes"][b]["size"][c].as<double>(), boxes[b].size_m[c],
                  1e-6);
    }
  EXPECT_NEAR(data["scene"]["bin"]["inner_radius"].as<double>(), scene().bin.inner_radius_m, 1e-9);
  EXPECT_NEAR(data["scene"]["cylinder"]["length"].as<double>(), scene().target.length_m, 1e-9);
  ASSERT_EQ(data["phases"].size(), 13u);
  EXPECT_EQ(data["phases"][5].as<std::string>(), "to_bin");
}

TEST(ViewData, DownsamplesTheTelemetryAndKeepsPhaseChangesAndTheEnd) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  const auto table = kr210::telemetry::read(csv.string());
  const auto data = view_data(dir, csv, "--rate 25");
  const auto t = data["telemetry"]["t"];
  const auto phase = data["telemetry"]["phase"];
  const auto& csv_t = table.column("t_s");
  const auto& csv_phase = table.column("phase");
  const double duration = csv_t.back() - csv_t.front();
  std::size_t changes = 0;
  for (std::size_t i = 1; i < csv_phase.size(); ++i)
    changes += csv_phase[i] != csv_phase[i - 1] ? 1 : 0;
  // 25 Hz plus the phase changes plus the last row, give or take one.
  const double expected = duration * 25.0 + 1.0 + static_cast<double>(changes);
  EXPECT_NEAR(static_cast<double>(t.size()), expected, 2.0 + static_cast<double>(changes));
  EXPECT_LE(static_cast<double>(t.size()), expected + 1.0);
  EXPECT_DOUBLE_EQ(t[t.size() - 1].as<double>(), csv_t.back());
  EXPECT_EQ(data["telemetry"]["q"].size(), 6 * t.size());
  EXPECT_EQ(data["telemetry"]["obj"].size(), 7 * t.size());
  // Every phase of the run is seen in the replay, in order.
  std::vector<int> seen;
  for (std::size_t i = 0; i < phase.size(); ++i)
    if (seen.empty() || seen.back() != phase[i].as<int>())
      seen.push_back(phase[i].as<int>());
  std::vector<int> all;
  for (const double p : csv_phase)
    if (all.empty() || all.back() != static_cast<int>(p))
      all.push_back(static_cast<int>(p));
  EXPECT_EQ(seen, all);
  // The last sample holds the last row's cylinder position.
  const auto obj = data["telemetry"]["obj"];
  EXPECT_NEAR(obj[obj.size() - 7].as<double>(), table.column("obj_x").back(), 1e-6);
  EXPECT_NEAR(obj[obj.size() - 5].as<double>(), table.column("obj_z").back(), 1e-6);
}

TEST(ViewData, RefusesAPageWithoutTheDataMarker) {
  TempDir dir;
  const auto csv = write_synthetic(dir, {});
  std::ofstream(dir / "page.html") << "<html></html>";
  const auto r = kr210ctl("view " + csv.string() + " --page " + (dir / "page.html").string() +
                              " --out " + (dir / "out.html").string(),
                          dir / "log");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("tools/viewer/build"), std::string::npos) << r.output;
}

/// A real run of the simulated pick-and-place, plotted: every commanded velocity within its limit
/// line; the simulated servos may overshoot it by at most 1 % of the limit.
TEST(PlotSim, PickAndPlaceRunStaysWithinTheVelocityLimitLines) {
  TempDir dir;
  const auto help = kr210ctl("--help", dir / "help");
  if (help.output.find("pick-place") == std::string::npos)
    GTEST_SKIP() << "kr210ctl has no pick-place command yet";
  const auto csv = dir / "real.csv";
  const auto run =
      kr210ctl("pick-place --backend sim --clock stepped --target 2 --telemetry " + csv.string(),
               dir / "run.log");
  ASSERT_EQ(run.status, 0) << run.output;
  const auto r = kr210ctl("plot " + csv.string() + " -o " + (dir / "real.png").string() +
                              " --data-out " + (dir / "data").string(),
                          dir / "log");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto violations = velocity_violations(dir / "data", 0.01);
  EXPECT_TRUE(violations.empty()) << describe(violations);
  const auto table = kr210::telemetry::read(csv.string());
  EXPECT_GT(table.rows(), 1000u);
}

}  // namespace
