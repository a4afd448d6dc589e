// The robot file loader: the shipped file loads and equals the factory defaults, and every kind
// of mistake is refused with file, key path and line in the message.
#include "kr210/config/robot.hpp"
#include "kr210/config/yaml_reader.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include "config_text.hpp"

#include <fstream>
#include <optional>
#include <sstream>
#include <string>

namespace kr210::config {
namespace {

using kr210::config::test::line_of;
using kr210::config::test::read_text;

const std::string& default_text() {
  static const std::string text = read_text(default_robot_path());
  return text;
}

// The default file with the first `from` replaced by `to`.
std::string edited(const std::string& from, const std::string& to) {
  std::string text = default_text();
  const std::size_t at = text.find(from);
  if (at == std::string::npos) {
    ADD_FAILURE() << "'" << from << "' not in config/kr210.yaml";
    return text;
  }
  return text.replace(at, from.size(), to);
}

std::optional<ConfigError> load_error(const std::string& text) {
  try {
    (void)load_robot_from_string(text, "bad_robot.yaml");
  } catch (const ConfigError& e) {
    return e;
  }
  return std::nullopt;
}

// Asserts an error at `key_path` on the line of `line_text` in `text`, whose message contains
// the file, key path, line and `found_part`.
void expect_error(const std::string& text, const std::string& key_path,
                  const std::string& line_text, const std::string& found_part) {
  const std::optional<ConfigError> error = load_error(text);
  ASSERT_TRUE(error.has_value()) << "accepted; expected an error at " << key_path;
  const std::string message = error->what();
  EXPECT_EQ(error->file(), "bad_robot.yaml") << message;
  EXPECT_EQ(error->key_path(), key_path) << message;
  const int line = line_of(text, line_text);
  EXPECT_EQ(error->line(), line) << message;
  EXPECT_GT(error->column(), 0) << message;
  EXPECT_NE(message.find("bad_robot.yaml:" + std::to_string(line) + ":"), std::string::npos)
      << message;
  EXPECT_NE(message.find("'" + key_path + "'"), std::string::npos) << message;
  EXPECT_NE(message.find(found_part), std::string::npos) << message;
}

TEST(RobotConfig, ShippedFileLoads) {
  const RobotConfig robot = load_robot(default_robot_path());
  EXPECT_EQ(robot.links[0].name, "base_link");
  EXPECT_EQ(robot.links[7].name, "gripper_link");
  EXPECT_EQ(robot.urdf_joints[6].name, "gripper_joint");
  EXPECT_DOUBLE_EQ(robot.links[3].mass_kg, 71.0);
  EXPECT_DOUBLE_EQ(robot.links[3].com_m.y(), 0.18344);
  EXPECT_DOUBLE_EQ(robot.links[4].inertia_diag_kg_m2.z(), 0.64);
  EXPECT_DOUBLE_EQ(robot.urdf_joints[3].origin_m.x(), 0.96);
  EXPECT_DOUBLE_EQ(robot.urdf_joints[3].origin_m.z(), -0.054);
  EXPECT_EQ(robot.urdf_joints[3].axis, Eigen::Vector3d::UnitX());
  EXPECT_DOUBLE_EQ(robot.urdf_joints[0].effort_limit, 300.0);
  EXPECT_DOUBLE_EQ(robot.gripper.close_command_m, 0.02);
  EXPECT_DOUBLE_EQ(robot.gripper.left_finger_origin_m.y(), 0.0725);
  // Degrees are converted: joint_3 -210 .. 65 deg, joint_1 123 deg/s.
  EXPECT_NEAR(robot.model.limits.lower_rad[2], -210.0 * kinematics::kPi / 180.0, 1e-15);
  EXPECT_NEAR(robot.model.limits.velocity_rad_s[0], 2.146755, 1e-6);
}

TEST(RobotConfig, FactoryDefaultsEqualTheShippedFile) {
  const kinematics::RobotModel file = load_robot(default_robot_path()).model;
  const kinematics::RobotModel factory = kinematics::kr210_defaults();
  for (std::size_t i = 0; i < file.joints.size(); ++i) {
    EXPECT_EQ(file.joints[i].alpha_rad, factory.joints[i].alpha_rad) << "row " << i;
    EXPECT_EQ(file.joints[i].a_m, factory.joints[i].a_m) << "row " << i;
    EXPECT_EQ(file.joints[i].d_m, factory.joints[i].d_m) << "row " << i;
    EXPECT_EQ(file.joints[i].theta_offset_rad, factory.joints[i].theta_offset_rad) << "row " << i;
  }
  EXPECT_EQ(file.tool.alpha_rad, factory.tool.alpha_rad);
  EXPECT_EQ(file.tool.a_m, factory.tool.a_m);
  EXPECT_EQ(file.tool.d_m, factory.tool.d_m);
  EXPECT_EQ(file.tool.theta_offset_rad, factory.tool.theta_offset_rad);
  EXPECT_EQ(file.dh_to_urdf, factory.dh_to_urdf);
  EXPECT_EQ(file.limits.lower_rad, factory.limits.lower_rad);
  EXPECT_EQ(file.limits.upper_rad, factory.limits.upper_rad);
  EXPECT_EQ(file.limits.velocity_rad_s, factory.limits.velocity_rad_s);
  EXPECT_EQ(file.limits.acceleration_rad_s2, factory.limits.acceleration_rad_s2);
  EXPECT_EQ(file.limits.jerk_rad_s3, factory.limits.jerk_rad_s3);
  EXPECT_EQ(file.selection_weights, factory.selection_weights);
  EXPECT_EQ(file.wrist_singularity_rad, factory.wrist_singularity_rad);
  EXPECT_EQ(file.shoulder_singularity_m, factory.shoulder_singularity_m);
  EXPECT_EQ(file.elbow_singularity_rad, factory.elbow_singularity_rad);
}

TEST(RobotConfig, DhToUrdfIsYaw180ThenPitchMinus90) {
  const kinematics::RobotModel model = load_robot(default_robot_path()).model;
  const Eigen::Matrix3d expected =
      (Eigen::AngleAxisd(kinematics::kPi, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(-kinematics::kPi / 2.0, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  EXPECT_TRUE(model.dh_to_urdf.isApprox(expected, 1e-15)) << model.dh_to_urdf;
}

TEST(RobotConfig, MissingKey) {
  const std::string text = edited("  jerk_rad_s3: [30, 30, 30, 60, 60, 75]\n", "");
  // A missing key is reported at its parent mapping, whose value starts at lower_deg.
  expect_error(text, "limits.jerk_rad_s3", "  lower_deg:", "missing");
}

TEST(RobotConfig, UnknownKeyNamesTheNearestAllowed) {
  const std::string text = edited("  velocity_deg_s:", "  velocity_deg_sec:");
  expect_error(text, "limits.velocity_deg_sec",
               "velocity_deg_sec:", "did you mean 'velocity_deg_s'");
}

TEST(RobotConfig, WrongType) {
  const std::string text =
      edited("tool: {alpha_deg: 0, a_m: 0, d_m: 0.303", "tool: {alpha_deg: 0, a_m: 0, d_m: long");
  expect_error(text, "kinematics.tool.d_m", "tool: {", "found 'long'; expected a finite number");
}

TEST(RobotConfig, WrongTypeMappingWhereNumberBelongs) {
  const std::string text = edited("  finger_effort_n: 100", "  finger_effort_n: {newton: 100}");
  expect_error(text, "gripper.finger_effort_n", "finger_effort_n:", "found a mapping");
}

TEST(RobotConfig, NotANumber) {
  const std::string text = edited("  finger_effort_n: 100", "  finger_effort_n: .nan");
  expect_error(text, "gripper.finger_effort_n", "finger_effort_n:", "not NaN or infinite");
}

TEST(RobotConfig, Infinite) {
  const std::string text = edited("upper_deg: [185,", "upper_deg: [.inf,");
  expect_error(text, "limits.upper_deg[0]", "upper_deg:", "not NaN or infinite");
}

TEST(RobotConfig, LowerLimitAboveUpper) {
  const std::string text = edited("upper_deg: [185, 85,", "upper_deg: [185, -50,");
  expect_error(text, "limits.upper_deg[1]", "upper_deg:", "not above lower -45 deg (joint_2)");
}

TEST(RobotConfig, EqualLimitsAreRefused) {
  const std::string text = edited("upper_deg: [185, 85, 65,", "upper_deg: [185, 85, -210,");
  expect_error(text, "limits.upper_deg[2]", "upper_deg:", "not above lower -210 deg (joint_3)");
}

TEST(RobotConfig, NonPositiveVelocity) {
  const std::string text = edited("velocity_deg_s: [123, 115,", "velocity_deg_s: [123, 0,");
  expect_error(text, "limits.velocity_deg_s[1]", "velocity_deg_s:", "expected a number > 0");
}

TEST(RobotConfig, NonPositiveAcceleration) {
  const std::string text =
      edited("acceleration_rad_s2: [6, 6, 6,", "acceleration_rad_s2: [6, 6, -6,");
  expect_error(text, "limits.acceleration_rad_s2[2]",
               "acceleration_rad_s2:", "found '-6'; expected a number > 0");
}

TEST(RobotConfig, NonPositiveJerk) {
  const std::string text =
      edited("jerk_rad_s3: [30, 30, 30, 60, 60, 75]", "jerk_rad_s3: [30, 30, 30, 60, 60, 0]");
  expect_error(text, "limits.jerk_rad_s3[5]", "jerk_rad_s3:", "found '0'; expected a number > 0");
}

TEST(RobotConfig, WrongNumberOfJoints) {
  const std::string text = edited("lower_deg: [-185, -45, -210, -350, -125, -350]",
                                  "lower_deg: [-185, -45, -210, -350, -125]");
  expect_error(text, "limits.lower_deg", "lower_deg:", "a sequence of 5 items");
}

TEST(RobotConfig, OutOfRangeThreshold) {
  const std::string text = edited("wrist_singularity_rad: 0.001", "wrist_singularity_rad: 5");
  expect_error(text, "ik.wrist_singularity_rad", "wrist_singularity_rad:", "<= 0.1");
}

TEST(RobotConfig, LinksInTheWrongOrder) {
  const std::string text = edited("- {name: link_2,", "- {name: link_9,");
  expect_error(text, "links[2].name", "name: link_9", "found 'link_9'; expected 'link_2'");
}

TEST(RobotConfig, UnphysicalInertia) {
  const std::string text =
      edited("inertia_diag_kg_m2: [40, 40, 10]", "inertia_diag_kg_m2: [40, 40, 100]");
  expect_error(text, "links[2].inertia_diag_kg_m2", "inertia_diag_kg_m2: [40, 40, 100]",
               "each <= the sum of the other two");
}

TEST(RobotConfig, AxisMustBeUnit) {
  const std::string text =
      edited("origin_m: [0.54, 0, 0], axis: [0, 1, 0]", "origin_m: [0.54, 0, 0], axis: [0, 1, 1]");
  expect_error(text, "urdf_joints[4].axis", "axis: [0, 1, 1]", "expected a unit vector");
}

TEST(RobotConfig, GripperCommandsWithinTravel) {
  const std::string text = edited("close_command_m: 0.02", "close_command_m: 0.2");
  expect_error(text, "gripper.close_command_m", "close_command_m:", "[-0.01, 0.06]");
}

TEST(RobotConfig, DhTableTheSolverCannotSolve) {
  const std::string text = edited("- {alpha_deg: 90, a_m: 0,", "- {alpha_deg: 45, a_m: 0,");
  // A sequence is located at its first item.
  expect_error(text, "kinematics.dh", "- {alpha_deg: 0, a_m: 0, d_m: 0.75",
               "closed-form IK cannot solve");
}

TEST(RobotConfig, UrdfChainThatDisagreesWithTheDhTable) {
  // joint_1 0.33 -> 0.34 m: the simulated arm would stand 1 cm taller than the controller's.
  const std::string text = edited("origin_m: [0, 0, 0.33]", "origin_m: [0, 0, 0.34]");
  expect_error(text, "urdf_joints", "- {name: joint_1,", "differs from the DH table by 0.01 m");
}

TEST(RobotConfig, YamlSyntaxError) {
  const std::string text = edited("  lower_deg: [-185,", "  lower_deg: [[-185,");
  const std::optional<ConfigError> error = load_error(text);
  ASSERT_TRUE(error.has_value());
  EXPECT_EQ(error->file(), "bad_robot.yaml");
  EXPECT_GT(error->line(), 0);
  EXPECT_NE(std::string(error->what()).find("YAML syntax error"), std::string::npos);
}

TEST(RobotConfig, MissingFile) {
  try {
    (void)load_robot("/nonexistent/kr210.yaml");
    FAIL() << "loaded a file that does not exist";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/kr210.yaml"), std::string::npos);
  }
}

TEST(RobotConfig, FixtureFilesNameTheirFileKeyAndLine) {
  const std::string dir = KR210_SOURCE_DIR "/tests/config/data/";
  try {
    (void)load_robot(dir + "robot_unknown_key.yaml");
    FAIL() << "accepted robot_unknown_key.yaml";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), dir + "robot_unknown_key.yaml");
    EXPECT_EQ(e.key_path(), "limts");
    EXPECT_EQ(e.line(), 4);
    EXPECT_NE(std::string(e.what()).find("did you mean 'limits'"), std::string::npos) << e.what();
  }
  try {
    (void)load_robot(dir + "robot_nan.yaml");
    FAIL() << "accepted robot_nan.yaml";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key_path(), "kinematics.dh[2].a_m");
    EXPECT_EQ(e.line(), 6);
    EXPECT_NE(std::string(e.what()).find(dir + "robot_nan.yaml:6:"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace kr210::config
