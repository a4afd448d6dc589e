// kr210ctl program check: a PTP + LIN + CIRC program with a taught point and a tool plans step by
// step; a refused step is reported with its number and the rest is not checked; a malformed step
// is bad input naming its line.
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace kr210::cli_test {
namespace {

TEST(Program, CheckPlansEveryStepAndReportsTheRefusedOne) {
  const auto dir = scratch_dir("program");
  const std::string points = (dir / "points.yaml").string();
  ASSERT_EQ(run_split("points save P1 --joints 0.2 0.3 -0.4 0.3 0.9 -0.2 --file " + points).status,
            0);
  // P1's pose from fk, to build LIN and CIRC targets near it.
  const auto f = parse_json(run_split("fk --json -- 0.2 0.3 -0.4 0.3 0.9 -0.2"));
  const double x = f["position"][0], y = f["position"][1], z = f["position"][2];
  const std::string rpy = "[" + std::to_string(f["rpy"][0].get<double>()) + ", " +
                          std::to_string(f["rpy"][1].get<double>()) + ", " +
                          std::to_string(f["rpy"][2].get<double>()) + "]";
  const auto xyz = [](double a, double b, double c) {
    return "[" + std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c) + "]";
  };
  const std::string good =
      "program:\n  steps:\n"
      "    - {move: ptp, point: P1}\n"
      "    - {move: lin, xyz_m: " +
      xyz(x, y + 0.3, z) + ", rpy_rad: " + rpy +
      ", tcp_speed_m_s: 0.5}\n"
      "    - {move: circ, via_m: " +
      xyz(x + 0.15, y + 0.15, z) + ", xyz_m: " + xyz(x, y, z) + ", rpy_rad: " + rpy +
      "}\n"
      "    - {move: ptp, joints_rad: [0, 0, 0, 0, 0.5, 0], speed_pct: 50}\n";
  const auto good_path = dir / "good.yaml";
  std::ofstream(good_path) << good;
  const Output ok = run_split("program check --json --points " + points + " " + good_path.string());
  ASSERT_EQ(ok.status, 0) << ok.out << ok.err;
  const auto report = parse_json(ok);
  EXPECT_EQ(report["ok"], true);
  ASSERT_EQ(report["steps"].size(), 4u);
  double sum = 0.0;
  for (const auto& s : report["steps"]) {
    EXPECT_EQ(s["status"], "ok");
    EXPECT_GT(s["duration_s"].get<double>(), 0.1);
    sum += s["duration_s"].get<double>();
  }
  EXPECT_NEAR(report["duration_s"].get<double>(), sum, 1e-9);
  EXPECT_EQ(report["steps"][2]["kind"], "circ");

  // Step 2 out of reach: refused with its number, steps 3.. unchecked.
  const auto bad_path = dir / "bad.yaml";
  std::ofstream(bad_path) << "program:\n  steps:\n"
                             "    - {move: ptp, point: P1}\n"
                             "    - {move: lin, xyz_m: [6, 0, 1], rpy_rad: " +
                                 rpy +
                                 "}\n"
                                 "    - {move: ptp, joints_rad: [0, 0, 0, 0, 0.5, 0]}\n";
  const Output refused = run_split("program check --points " + points + " " + bad_path.string());
  EXPECT_EQ(refused.status, 1);
  EXPECT_TRUE(contains(refused.out, "step 2 lin  refused (unreachable)")) << refused.out;
  EXPECT_TRUE(contains(refused.out, "steps 3..3 not checked")) << refused.out;

  // A typo in a step: bad input naming the line.
  const auto typo_path = dir / "typo.yaml";
  std::ofstream(typo_path) << "program:\n  steps:\n    - {move: ptp, point: P1}\n"
                              "    - {move: lin, xyz: [1, 0, 1], rpy_rad: [0, 0, 0]}\n";
  const Output typo = run_split("program check --points " + points + " " + typo_path.string());
  EXPECT_EQ(typo.status, 2);
  EXPECT_TRUE(contains(typo.err, ":4:")) << typo.err;
  // An unknown point is bad input too.
  const auto unknown_path = dir / "unknown.yaml";
  std::ofstream(unknown_path) << "program:\n  steps:\n    - {move: ptp, point: P9}\n";
  EXPECT_EQ(run_split("program check --points " + points + " " + unknown_path.string()).status, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace kr210::cli_test
