// kr210ctl points save | list | show: a points file written and read back, the pose of the
// saved joints (fk with the tool and base), the measured joints of a backend, replacement and
// the errors.
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

namespace kr210::cli_test {
namespace {

TEST(Points, SaveListShowRoundTrip) {
  const auto dir = scratch_dir("points");
  const std::string file = " --file " + (dir / "points.yaml").string();
  const std::string q = "0.1 0.2 -0.3 0.4 0.5 -0.6";
  const Output saved = run_split("points save P1 --json --joints " + q + file);
  ASSERT_EQ(saved.status, 0) << saved.err;
  const auto p1 = parse_json(saved);
  EXPECT_EQ(p1["replaced"], false);
  EXPECT_EQ(p1["tool"], "gripper");
  EXPECT_EQ(p1["base"], "robot");
  // The pose is fk of the joints.
  const Output fk = run_split("fk --json -- " + q);
  ASSERT_EQ(fk.status, 0);
  const auto f = parse_json(fk);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(p1["position"][i].get<double>(), f["position"][i].get<double>(), 1e-12);
    EXPECT_NEAR(p1["rpy"][i].get<double>(), f["rpy"][i].get<double>(), 1e-12);
  }
  // A second point with another tool, and P1 again (replaced, not added).
  ASSERT_EQ(run_split("points save P2 --tool fingertips --joints 0 0.1 0.1 0 0.8 0" + file).status,
            0);
  const Output again = run_split("points save P1 --json --joints 0.1 0.2 -0.3 0.4 0.5 0" + file);
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(parse_json(again)["replaced"], true);
  const Output list = run_split("points list --json" + file);
  ASSERT_EQ(list.status, 0) << list.err;
  const auto points = parse_json(list)["points"];
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0]["name"], "P1");
  EXPECT_EQ(points[1]["name"], "P2");
  EXPECT_EQ(points[1]["tool"], "fingertips");
  EXPECT_NEAR(points[0]["joints"][5].get<double>(), 0.0, 1e-15);
  const Output show = run_split("points show P1 --json" + file);
  ASSERT_EQ(show.status, 0) << show.err;
  const double expected[6] = {0.1, 0.2, -0.3, 0.4, 0.5, 0.0};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(parse_json(show)["joints"][i].get<double>(), expected[i]);  // 17 digits: exact
  }
  const Output text = run_split("points show P2" + file);
  EXPECT_EQ(text.status, 0);
  EXPECT_TRUE(contains(text.out, "tool fingertips in base robot")) << text.out;
  // Errors: an unknown point (1), a bad name, an unknown tool (2).
  EXPECT_EQ(run_split("points show P3" + file).status, 1);
  EXPECT_EQ(run_split("points save 'a b' --joints " + q + file).status, 2);
  EXPECT_EQ(run_split("points save P4 --tool nonesuch --joints " + q + file).status, 2);
  std::filesystem::remove_all(dir);
}

TEST(Points, SaveTakesTheMeasuredJointsOfTheBackend) {
  const auto dir = scratch_dir("points-backend");
  const std::string file = " --file " + (dir / "points.yaml").string();
  for (const char* backend : {"loopback", "sim"}) {
    const Output saved =
        run_split(std::string("points save HERE --json --backend ") + backend + file);
    ASSERT_EQ(saved.status, 0) << backend << ": " << saved.err;
    const auto p = parse_json(saved);
    // Both start at rest at the zero position (loopback: its initial_q default; sim: the arm
    // spawns there): read back within 1e-4 rad.
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(p["joints"][i].get<double>(), 0.0, 1e-4) << backend << " joint " << i + 1;
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Points, ABrokenFileIsBadInputNamingTheLine) {
  const auto dir = scratch_dir("points-bad");
  const auto path = dir / "points.yaml";
  std::ofstream(path) << "points:\n  - name: P1\n    joints_rad: [0, 0, 0]\n    tool: gripper\n"
                         "    base: robot\n    xyz_m: [0, 0, 0]\n    rpy_rad: [0, 0, 0]\n";
  const Output r = run_split("points list --file " + path.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(contains(r.err, ":3:")) << r.err;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace kr210::cli_test
