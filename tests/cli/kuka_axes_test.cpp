// kr210ctl run --kuka: --joints given as KUKA axis angles A1..A6 [deg] (docs/rsi.md).
#include "cli_run.hpp"

namespace kr210::cli_test {
namespace {

TEST(CliKuka, KukaHomeIsTheModelsZero) {
  const auto r = run_split(
      "run --backend loopback --clock stepped --kuka --joints 0 -90 90 0 0 0 --repeat 1 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = parse_json(r);
  ASSERT_TRUE(j.contains("q_cmd_kuka_deg")) << r.out;
  const std::vector<double> kuka = j["q_cmd_kuka_deg"];
  const std::vector<double> home = {0, -90, 90, 0, 0, 0};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(kuka[i], home[i], 1e-9) << i;  // target and back: ends where it began, at HOME
  }
  for (const double q : j["q_cmd"]) {
    EXPECT_NEAR(q, 0.0, 1e-12);
  }
}

TEST(CliKuka, AnglesBeyondTheModelsLimitsAreBadInput) {
  // A2 = -140 deg (KUKA's lower end) is joint_2 = -50 deg, below the model's -45.
  const auto r =
      run_split("run --backend loopback --clock stepped --kuka --joints 0 -140 90 0 0 0");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("joint 2"), std::string::npos) << r.err;
  const auto ok = run_split(
      "run --backend loopback --clock stepped --kuka --joints 10 -80 100 20 30 40 --json");
  EXPECT_EQ(ok.status, 0) << ok.err;
}

TEST(CliKuka, KukaIsNotCombinedWithDeg) {
  const auto r =
      run_split("run --backend loopback --clock stepped --kuka --deg --joints 0 -90 90 0 0 0");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--kuka"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace kr210::cli_test
