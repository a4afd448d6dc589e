// The frames file (config/frames.yaml): the shipped file loads, the built-in gripper tool is the
// kinematics' gripper_link (nothing changes without --tool), the pose arithmetic of a tool and a
// base, and the mistakes a user makes are refused with their line.
#include "kr210/config/frames.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/yaml_reader.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <optional>
#include <stdexcept>
#include <string>

namespace kr210::config {
namespace {

using kinematics::Pose;

const RobotConfig& robot() {
  static const RobotConfig r = load_robot(default_robot_path());
  return r;
}

std::optional<ConfigError> frames_error(const std::string& text) {
  try {
    (void)load_frames_from_string(text, "bad_frames.yaml", robot());
  } catch (const ConfigError& e) {
    return e;
  }
  return std::nullopt;
}

TEST(Frames, ShippedFileLoadsWithTheBuiltInFramesFirst) {
  const FramesConfig frames = load_frames(default_frames_path(), robot());
  ASSERT_GE(frames.tools.size(), 2u);
  ASSERT_GE(frames.bases.size(), 2u);
  EXPECT_EQ(frames.tools[0].name, kDefaultTool);
  EXPECT_EQ(frames.bases[0].name, kDefaultBase);
  ASSERT_NE(frames.tool("fingertips"), nullptr);
  EXPECT_NEAR(frames.tool("fingertips")->pose.translation().x(), 0.335, 1e-12);
  ASSERT_NE(frames.base("table"), nullptr);
  EXPECT_EQ(frames.tool("nonesuch"), nullptr);
}

TEST(Frames, DefaultToolAndBaseAreTheGripperLinkInBaseLink) {
  const ToolBase tb = select_frames(default_frames(robot()), robot(), kDefaultTool, kDefaultBase);
  EXPECT_TRUE(tb.tcp_in_gripper.isApprox(Pose::Identity(), 1e-15));
  EXPECT_TRUE(tb.base_in_robot.isApprox(Pose::Identity(), 1e-15));
  const kinematics::JointVector q =
      (kinematics::JointVector() << 0.3, -0.2, 0.4, 1.0, -0.7, 0.2).finished();
  const Pose gripper = kinematics::forward(robot().model, q);
  EXPECT_TRUE(tcp_in_base(tb, gripper).isApprox(gripper, 1e-15));
  EXPECT_TRUE(gripper_target(tb, gripper).isApprox(gripper, 1e-15));
}

TEST(Frames, ToolIsRelativeToTheFlangeAndBaseToBaseLink) {
  const FramesConfig frames = load_frames_from_string(
      "frames:\n"
      "  tools:\n"
      "    - {name: probe, xyz_m: [0.41, 0.02, -0.03], rpy_deg: [0, 90, 0]}\n"
      "  bases:\n"
      "    - {name: shelf, xyz_m: [1.5, -0.2, 0.8], rpy_deg: [0, 0, -30]}\n",
      "frames.yaml", robot());
  const ToolBase tb = select_frames(frames, robot(), "probe", "shelf");
  const kinematics::JointVector q =
      (kinematics::JointVector() << -0.4, 0.1, 0.2, 0.5, 0.9, -1.2).finished();
  // The flange (link_6) by the URDF chain, independent of gripper_link and the DH table.
  std::array<Pose, 8> links;
  urdf_link_frames(robot(), q, links);
  const Pose flange = links[6];
  const Pose probe_in_flange = frames.tool("probe")->pose;
  const Pose tcp_robot = flange * probe_in_flange;
  const Pose tcp_shelf = frames.base("shelf")->pose.inverse() * tcp_robot;
  const Pose got = tcp_in_base(tb, kinematics::forward(robot().model, q));
  EXPECT_LE((got.translation() - tcp_shelf.translation()).norm(), 1e-9);
  EXPECT_LE((got.linear() - tcp_shelf.linear()).norm(), 1e-9);
  EXPECT_LE((tcp_in_robot(tb, tcp_shelf).translation() - tcp_robot.translation()).norm(), 1e-9);
  // IK of gripper_target(TCP pose) gives back q among its solutions.
  kinematics::IkResult ik;
  ASSERT_EQ(kinematics::inverse(robot().model, gripper_target(tb, tcp_shelf), q, ik),
            kinematics::IkStatus::ok);
  const std::optional<int> best = kinematics::select_nearest(robot().model, ik, q);
  ASSERT_TRUE(best);
  EXPECT_LE((ik.solutions[static_cast<std::size_t>(*best)].q - q).norm(), 1e-9);
}

TEST(Frames, AToolMayCarryAPayload) {
  const FramesConfig frames = load_frames_from_string(
      "frames:\n"
      "  tools:\n"
      "    - {name: box, xyz_m: [0.4, 0, 0], rpy_deg: [0, 0, 0],\n"
      "       payload: {mass_kg: 25, cog_m: [0.35, 0, 0.02], inertia_diag_kg_m2: [0.2, 0.3, "
      "0.3]}}\n",
      "frames.yaml", robot());
  const Payload& p = frames.tool("box")->payload;
  EXPECT_EQ(p.mass_kg, 25.0);
  EXPECT_EQ(p.cog_m, Eigen::Vector3d(0.35, 0, 0.02));
  EXPECT_EQ(p.inertia_diag_kg_m2, Eigen::Vector3d(0.2, 0.3, 0.3));
  EXPECT_EQ(frames.tool(kDefaultTool)->payload.mass_kg, 0.0);  // the gripper carries none
  // Bases carry no payload; a negative mass is refused.
  EXPECT_TRUE(
      frames_error("frames:\n  bases:\n    - {name: b, xyz_m: [0, 0, 0], rpy_deg: [0, 0, "
                   "0], payload: {mass_kg: 1, cog_m: [0, 0, 0], inertia_diag_kg_m2: [0, "
                   "0, 0]}}\n"));
  EXPECT_TRUE(
      frames_error("frames:\n  tools:\n    - {name: t, xyz_m: [0, 0, 0], rpy_deg: [0, 0, "
                   "0], payload: {mass_kg: -1, cog_m: [0, 0, 0], inertia_diag_kg_m2: [0, "
                   "0, 0]}}\n"));
}

TEST(Frames, MistakesAreRefusedWithTheirLine) {
  const std::string head = "frames:\n  tools:\n";
  auto e = frames_error(head + "    - {name: gripper, xyz_m: [0, 0, 0], rpy_deg: [0, 0, 0]}\n");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line(), 3);
  EXPECT_NE(std::string(e->what()).find("built in"), std::string::npos) << e->what();
  e = frames_error(head + "    - {name: a, xyz_m: [0, 0, 0], rpy_deg: [0, 0, 0]}\n" +
                   "    - {name: a, xyz_m: [0, 0, 1], rpy_deg: [0, 0, 0]}\n");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line(), 4);
  e = frames_error(head + "    - {name: a, xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}\n");
  ASSERT_TRUE(e);
  EXPECT_NE(std::string(e->what()).find("xyz"), std::string::npos) << e->what();
  e = frames_error(head + "    - {name: a, xyz_m: [0, 0], rpy_deg: [0, 0, 0]}\n");
  ASSERT_TRUE(e);
  e = frames_error(head + "    - {name: 'a b', xyz_m: [0, 0, 0], rpy_deg: [0, 0, 0]}\n");
  ASSERT_TRUE(e);
  e = frames_error("tools: []\n");
  ASSERT_TRUE(e);
  EXPECT_THROW((void)select_frames(default_frames(robot()), robot(), "probe", kDefaultBase),
               std::invalid_argument);
  EXPECT_THROW((void)select_frames(default_frames(robot()), robot(), kDefaultTool, "shelf"),
               std::invalid_argument);
}

}  // namespace
}  // namespace kr210::config
