// --tool, --base and CIRC on the command line: fk and ik of a second tool's TCP, a base frame
// that is rotated and shifted gives the same physical motion as the same pose written in the
// robot frame, plan circ and the TCP speed option.
#include "cli_run.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace kr210::cli_test {
namespace {

std::string frame_test_numbers(const std::vector<double>& values) {
  std::ostringstream out;
  out.precision(17);
  for (const double v : values) {
    out << ' ' << v;
  }
  return out.str();
}

/// The rows of a plan CSV (header dropped) as numbers.
std::vector<std::vector<double>> frame_test_csv(const std::string& text) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) {
      row.push_back(std::stod(cell));
    }
    rows.push_back(row);
  }
  return rows;
}

std::string frames_file(const std::filesystem::path& dir) {
  const auto path = dir / "frames.yaml";
  std::ofstream(path) << "frames:\n"
                         "  tools:\n"
                         "    - {name: probe, xyz_m: [0.4, 0.05, 0.0], rpy_deg: [0, 30, 0]}\n"
                         "  bases:\n"
                         "    - {name: shelf, xyz_m: [0.9, -0.6, 0.4], rpy_deg: [10, -5, 40]}\n";
  return path.string();
}

TEST(Frames, FkAndIkOfASecondTool) {
  const auto dir = scratch_dir("frames-fk");
  const std::string frames = " --frames " + frames_file(dir);
  const std::string q = " -- 0.2 0.3 -0.4 0.3 0.9 -0.2";
  const Output plain = run_split("fk --json" + q);
  const Output probe = run_split("fk --json --tool probe" + frames + q);
  ASSERT_EQ(plain.status, 0) << plain.err;
  ASSERT_EQ(probe.status, 0) << probe.err;
  const auto a = parse_json(plain);
  const auto b = parse_json(probe);
  // The probe's TCP is 0.4 - 0.11 = 0.29 m along gripper_link's x and 0.05 m along its y.
  const Eigen::Quaterniond r(a["quaternion"][3], a["quaternion"][0], a["quaternion"][1],
                             a["quaternion"][2]);
  const Eigen::Vector3d expected =
      Eigen::Vector3d(a["position"][0], a["position"][1], a["position"][2]) +
      r * Eigen::Vector3d(0.29, 0.05, 0.0);
  const Eigen::Vector3d got(b["position"][0], b["position"][1], b["position"][2]);
  EXPECT_LE((got - expected).norm(), 1e-9);
  // ik of that TCP pose with the same tool finds the joints again.
  std::vector<double> pose{got.x(), got.y(), got.z(), b["rpy"][0], b["rpy"][1], b["rpy"][2]};
  const Output ik = run_split("ik --json --tool probe --seed 0.2 0.3 -0.4 0.3 0.9 -0.2" + frames +
                              " --" + frame_test_numbers(pose));
  ASSERT_EQ(ik.status, 0) << ik.err;
  const auto solutions = parse_json(ik);
  const auto& best = solutions["solutions"][solutions["best"].get<int>()]["q"];
  const double expected_q[6] = {0.2, 0.3, -0.4, 0.3, 0.9, -0.2};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(best[i].get<double>(), expected_q[i], 1e-9) << i;
  }
  const Output unknown = run_split("fk --tool nonesuch" + frames + q);
  EXPECT_EQ(unknown.status, 2);
  EXPECT_TRUE(contains(unknown.err, "probe")) << unknown.err;  // names the known tools
  std::filesystem::remove_all(dir);
}

TEST(Frames, RotatedShiftedBaseIsTheSameMotionAsTheRobotFramePose) {
  const auto dir = scratch_dir("frames-base");
  const std::string frames = " --frames " + frames_file(dir);
  const std::string from = " --from 0.2 0.3 -0.4 0.3 0.9 -0.2";
  // A target in the shelf frame, and the same pose in the robot frame computed here.
  const Eigen::Vector3d p_shelf(0.8, 0.9, 0.5);
  const Eigen::Vector3d rpy_shelf(0.1, 1.2, -0.3);
  kinematics::Pose base = kinematics::Pose::Identity();
  base.translation() = Eigen::Vector3d(0.9, -0.6, 0.4);
  base.linear() = kinematics::rotation_from_rpy(
      kinematics::deg_to_rad(10), kinematics::deg_to_rad(-5), kinematics::deg_to_rad(40));
  kinematics::Pose in_shelf = kinematics::Pose::Identity();
  in_shelf.translation() = p_shelf;
  in_shelf.linear() = kinematics::rotation_from_rpy(rpy_shelf.x(), rpy_shelf.y(), rpy_shelf.z());
  const kinematics::Pose in_robot = base * in_shelf;
  const Eigen::Vector3d rpy_robot = kinematics::rpy_from_rotation(in_robot.linear());
  const Output shelf = run_split("plan lin --period 0.01 --base shelf" + frames + from + " --" +
                                 frame_test_numbers({p_shelf.x(), p_shelf.y(), p_shelf.z(),
                                                     rpy_shelf.x(), rpy_shelf.y(), rpy_shelf.z()}));
  const Output robot =
      run_split("plan lin --period 0.01" + from + " --" +
                frame_test_numbers({in_robot.translation().x(), in_robot.translation().y(),
                                    in_robot.translation().z(), rpy_robot.x(), rpy_robot.y(),
                                    rpy_robot.z()}));
  ASSERT_EQ(shelf.status, 0) << shelf.err;
  ASSERT_EQ(robot.status, 0) << robot.err;
  const auto a = frame_test_csv(shelf.out);
  const auto b = frame_test_csv(robot.out);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 10u);
  double worst = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (std::size_t c = 0; c < 7; ++c) {  // t, q1..q6
      worst = std::max(worst, std::abs(a[k][c] - b[k][c]));
    }
  }
  EXPECT_LE(worst, 1e-7);  // the CSV's 9 digits
  // And the shelf-frame target is not the robot-frame one: the base did change the motion.
  const Output naive = run_split("plan lin --period 0.01" + from + " --" +
                                 frame_test_numbers({p_shelf.x(), p_shelf.y(), p_shelf.z(),
                                                     rpy_shelf.x(), rpy_shelf.y(), rpy_shelf.z()}));
  if (naive.status == 0) {
    const auto c = frame_test_csv(naive.out);
    EXPECT_GT(std::abs(c.back()[1] - a.back()[1]) + std::abs(c.back()[2] - a.back()[2]), 1e-3);
  }
  std::filesystem::remove_all(dir);
}

TEST(Circ, PlanCircOnTheCommandLineAndTcpSpeed) {
  // From the start's TCP (fk) a quarter-ish arc in the horizontal plane.
  const std::string q = "0.2 0.3 -0.4 0.3 0.9 -0.2";
  const Output fk = run_split("fk --json -- " + q);
  ASSERT_EQ(fk.status, 0);
  const auto f = parse_json(fk);
  const double x = f["position"][0], y = f["position"][1], z = f["position"][2];
  const std::string rpy = frame_test_numbers({f["rpy"][0], f["rpy"][1], f["rpy"][2]});
  // The arc passes the shelf of the default scene: this test is of the arc, so the bare arm.
  const std::string args = " --no-scene --period 0.01 --from " + q + " --" +
                           frame_test_numbers({x + 0.2, y + 0.2, z, x + 0.4, y, z}) + rpy;
  const Output fast = run_split("plan circ" + args);
  ASSERT_EQ(fast.status, 0) << fast.err;
  const Output slow = run_split("plan circ --tcp-speed 0.1" + args);
  ASSERT_EQ(slow.status, 0) << slow.err;
  // Arc length pi * 0.2 m = 0.63 m: at 0.1 m/s over 6 s; at the 2 m/s default well under.
  EXPECT_GT(frame_test_csv(slow.out).back()[0], 6.0);
  EXPECT_LT(frame_test_csv(fast.out).back()[0], 3.0);
  EXPECT_EQ(run_split("plan circ --tcp-speed 0.1 --speed 50" + args).status, 2);
  // Collinear points: no circle, bad input to the planner (exit 1 with the reason).
  const Output line = run_split("plan circ --period 0.01 --from " + q + " --" +
                                frame_test_numbers({x + 0.2, y, z, x + 0.4, y, z}) + rpy);
  EXPECT_EQ(line.status, 1);
  EXPECT_TRUE(contains(line.err, "no circle")) << line.err;
}

}  // namespace
}  // namespace kr210::cli_test
