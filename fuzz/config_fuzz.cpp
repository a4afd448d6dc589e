// libFuzzer target: every configuration loader (robot, scene, controller, can, rsi) on arbitrary
// text.
//
// The first byte picks the loader (the rest is the file's text), so one corpus of the shipped
// files serves all four. Every input either loads or is refused with a ConfigError whose message
// starts with "<name>:<line>:<col>: key '" and whose line and column are > 0; any other exception,
// a crash, a sanitizer report or an allocation over -malloc_limit_mb is a failure.
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/rsi.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace cfg = kr210::config;

namespace {

constexpr const char* kName = "fuzz.yaml";

[[noreturn]] void die(const char* what, const std::string& detail) {
  std::fprintf(stderr, "config_fuzz: %s: %s\n", what, detail.c_str());
  std::abort();
}

void check_message(const cfg::ConfigError& e) {
  const std::string message = e.what();
  const std::string prefix = std::string(kName) + ":" + std::to_string(e.line()) + ":" +
                             std::to_string(e.column()) + ": key '";
  if (e.file() != kName || e.line() <= 0 || e.column() <= 0 ||
      message.compare(0, prefix.size(), prefix) != 0 || e.found().empty() || e.expected().empty()) {
    die("a rejection without file:line:col", message);
  }
}

const cfg::RobotConfig& shipped_robot() {
  static const cfg::RobotConfig robot = cfg::load_robot(cfg::default_robot_path());
  return robot;
}

void load(std::uint8_t selector, const std::string& text) {
  switch (selector % 6) {
    case 0:
      (void)cfg::load_robot_from_string(text, kName);
      break;
    case 1:
      (void)cfg::load_scene_from_string(text, kName);
      break;
    case 2:
      (void)cfg::load_scene_from_string(text, kName, shipped_robot());
      break;
    case 3:
      (void)cfg::load_controller_from_string(text, kName);
      break;
    case 4:
      (void)cfg::parse_can_config(text, kName);
      break;
    default:
      (void)cfg::parse_rsi_config(text, kName);
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  (void)shipped_robot();  // outside the inputs: its allocations are not charged to one
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) {
    return 0;
  }
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    load(data[0], text);
  } catch (const cfg::ConfigError& e) {
    check_message(e);
  } catch (const std::exception& e) {
    die("an exception that is not a ConfigError", e.what());
  }
  return 0;
}
