// Values each fine on their own that the rest of the system cannot use: refused by the loader,
// with the line, instead of later at bring-up or on the first move.
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include "config_text.hpp"

#include <algorithm>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

namespace kr210::config {
namespace {

using kr210::config::test::line_of;
using kr210::config::test::read_text;
using kr210::config::test::replaced;

const RobotConfig& shipped_robot() {
  static const RobotConfig robot = load_robot(default_robot_path());
  return robot;
}

std::optional<ConfigError> scene_error(const std::string& text) {
  try {
    (void)load_scene_from_string(text, "scene.yaml", shipped_robot());
  } catch (const ConfigError& e) {
    return e;
  }
  return std::nullopt;
}

std::optional<ConfigError> can_error(const std::string& text) {
  try {
    (void)parse_can_config(text, "can.yaml");
  } catch (const ConfigError& e) {
    return e;
  }
  return std::nullopt;
}

const std::string kHome = "home_joints: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]";

TEST(CrossFieldConfig, HomeJointsOutsideTheJointLimitsNameTheJointValueAndRange) {
  // joint_2's limits are [-45, 85] deg: -1.0 rad is -57.3 deg.
  const std::string text = replaced(read_text(default_scene_path()), kHome,
                                    "home_joints: [0.0, -1.0, 0.0, 0.0, 0.0, 0.0]");
  EXPECT_NO_THROW(
      (void)load_scene_from_string(text, "scene.yaml"));  // without a robot: ranges only
  const auto e = scene_error(text);
  ASSERT_TRUE(e) << "home outside joint_2's limits accepted";
  EXPECT_EQ(e->key_path(), "task.home_joints[1]");
  EXPECT_EQ(e->line(), line_of(text, "home_joints:"));
  EXPECT_GT(e->column(), 0);
  EXPECT_NE(e->found().find("'-1.0' rad for joint_2 (-57.2958 deg)"), std::string::npos)
      << e->what();
  EXPECT_NE(e->expected().find("joint_2 within its limits [-0.785398, 1.48353] rad ([-45, 85] deg"),
            std::string::npos)
      << e->what();
  // At the limit itself is inside.
  const std::string at_limit =
      replaced(read_text(default_scene_path()), kHome,
               "home_joints: [0.0, 0.0, 0.0, 0.0, 0.0, 6.1086523819801535]");
  EXPECT_FALSE(scene_error(at_limit)) << scene_error(at_limit)->what();
  // The shipped pair agrees.
  EXPECT_FALSE(scene_error(read_text(default_scene_path())));
}

TEST(CrossFieldConfig, HomeJointsFromTheFileAreChecked) {
  EXPECT_NO_THROW((void)load_scene(default_scene_path(), shipped_robot()));
}

TEST(CrossFieldConfig, InterpolationPeriodOfTheCanCycle) {
  const auto p250 = interpolation_period(250.0);
  ASSERT_TRUE(p250);
  EXPECT_EQ(p250->value, 4);
  EXPECT_EQ(p250->exponent, -3);
  const auto p400 = interpolation_period(400.0);
  ASSERT_TRUE(p400);
  EXPECT_EQ(p400->value, 25);
  EXPECT_EQ(p400->exponent, -4);
  const auto p4000 = interpolation_period(4000.0);
  ASSERT_TRUE(p4000);
  EXPECT_EQ(p4000->value, 25);  // 250 us, as 25 x 10^-5 s
  EXPECT_EQ(p4000->exponent, -5);
  const auto p255us = interpolation_period(1e6 / 255.0);  // 255 us: only in microseconds
  ASSERT_TRUE(p255us);
  EXPECT_EQ(p255us->value, 255);
  EXPECT_EQ(p255us->exponent, -6);
  EXPECT_FALSE(interpolation_period(1e6 / 977.0));   // 977 us: a whole us, but over 255 of them
  EXPECT_FALSE(interpolation_period(1e6 / 2560.0));  // 2560 us: no value <= 255 of any unit
  EXPECT_FALSE(interpolation_period(333.0));         // 3003.003 us
  EXPECT_FALSE(interpolation_period(3.0));           // 333 ms > 255 ms
  EXPECT_FALSE(interpolation_period(0.0));
  ASSERT_TRUE(interpolation_period(1000.0 / 3.0));  // exactly 3 ms
  EXPECT_EQ(interpolation_period(1000.0 / 3.0)->value, 3);
}

TEST(CrossFieldConfig, CanRateWhosePeriodTheDrivesCannotBeToldIsRefused) {
  const std::string shipped = read_text(default_can_config_path());
  const std::string text = replaced(shipped, "rate_hz: 250", "rate_hz: 333");
  const auto e = can_error(text);
  ASSERT_TRUE(e) << "rate_hz 333 accepted";
  EXPECT_EQ(e->key_path(), "rate_hz");
  EXPECT_EQ(e->line(), line_of(text, "rate_hz: 333"));
  EXPECT_NE(e->found().find("3003"), std::string::npos) << e->what();
  EXPECT_NE(e->expected().find("0x60C2"), std::string::npos) << e->what();
  EXPECT_FALSE(can_error(replaced(shipped, "rate_hz: 250", "rate_hz: 400")));
  EXPECT_FALSE(can_error(replaced(shipped, "rate_hz: 250", "rate_hz: 125")));
  EXPECT_TRUE(can_error(replaced(shipped, "rate_hz: 250", "rate_hz: 2")));
}

TEST(CrossFieldConfig, PdoObjectsOfTheWrongSizeOrDirectionAreRefused) {
  const std::string shipped = read_text(default_can_config_path());
  const std::string short_position =
      replaced(shipped, "{index: 0x6064, sub: 0, bits: 32}", "{index: 0x6064, sub: 0, bits: 16}");
  const auto size = can_error(short_position);
  ASSERT_TRUE(size);
  EXPECT_EQ(size->key_path(), "pdo.tpdo[0].entries[1].bits");
  EXPECT_EQ(size->line(), line_of(short_position, "{index: 0x6064"));
  EXPECT_NE(size->expected().find("32 bits"), std::string::npos) << size->what();

  const std::string status_in_rpdo = replaced(shipped, "{index: 0x607A, sub: 0, bits: 32}",
                                              "{index: 0x607A, sub: 0, bits: 32}\n"
                                              "        - {index: 0x6041, sub: 0, bits: 16}");
  const auto direction = can_error(status_in_rpdo);
  ASSERT_TRUE(direction);
  EXPECT_EQ(direction->key_path(), "pdo.rpdo[0].entries[2].index");
  EXPECT_NE(direction->expected().find("only in a TPDO"), std::string::npos) << direction->what();

  const std::string no_target = replaced(
      shipped, "        - {index: 0x607A, sub: 0, bits: 32}   # target position [counts]\n", "");
  const auto missing = can_error(no_target);
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->key_path(), "pdo.rpdo");
  EXPECT_NE(missing->found().find("0x607A (target position) mapped 0 times"), std::string::npos)
      << missing->what();
}

// The case: 8388608 passed the loader (up to 64 MiB) and crashed the control thread, whose
// own stack it is, with the drives enabled.
TEST(CrossFieldConfig, PrefaultStackBeyondTheControlThreadsStackIsRefused) {
  try {
    (void)load_controller_from_string("realtime:\n  prefault_stack_bytes: 8388608\n", "c.yaml");
    FAIL() << "8 MiB of stack prefault accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key_path(), "realtime.prefault_stack_bytes");
    EXPECT_EQ(e.line(), 2);
    EXPECT_NE(e.expected().find("[0, 1048576]"), std::string::npos) << e.what();
  }
  EXPECT_EQ(load_controller_from_string("realtime: {prefault_stack_bytes: 1048576}\n", "c.yaml")
                .realtime.prefault_stack_bytes,
            1048576);
}

}  // namespace
}  // namespace kr210::config
