// The "can" backend: six CiA 402 drives on a SocketCAN bus (can_backend/can_hardware.hpp),
// configured from the command's --can-config file, else the file the environment variable
// KR210_CAN_CONFIG names, else config/can.yaml.
// Options: can_interface = NAME (overrides `interface:`), can_gripper = none | ideal (the drive bus
// has no gripper: `none` reports every gripper command done at once and never holding; `ideal`
// stands in an ideal gripper, for sequences that need grasp feedback).
#include "backend_registry.hpp"
#include "command.hpp"
#include "kr210/can_backend/can_hardware.hpp"
#include "kr210/config/can.hpp"

#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace kr210::cli {
namespace {

// Test only: KR210_TEST_CRASH=segv|abort|throw|overflow|segv-thread[@SECONDS] (default 0.5 s)
// crashes the control thread inside write() that long after activation
// (tests/can_backend/failsafe_vcan_test).
void apply_test_crash(can_backend::CanHardware& can) {
  const char* env = std::getenv("KR210_TEST_CRASH");
  if (env == nullptr || *env == '\0') {
    return;
  }
  const std::string text = env;
  const auto at = text.find('@');
  const std::string kind = text.substr(0, at);
  double after_s = 0.5;
  if (at != std::string::npos) {
    try {
      std::size_t used = 0;
      after_s = std::stod(text.substr(at + 1), &used);
      if (used != text.size() - at - 1 || !(after_s >= 0.0 && after_s < 3600.0)) {
        throw std::invalid_argument("range");
      }
    } catch (const std::exception&) {
      throw std::runtime_error(
          "KR210_TEST_CRASH='" + text +
          "': expected segv|abort|throw|overflow|segv-thread[@SECONDS], 0 <= SECONDS "
          "< 3600");
    }
  }
  const int code = kind == "segv"          ? 1
                   : kind == "abort"       ? 2
                   : kind == "throw"       ? 3
                   : kind == "overflow"    ? 4
                   : kind == "segv-thread" ? 5
                                           : 0;
  if (code == 0) {
    throw std::runtime_error("KR210_TEST_CRASH='" + text +
                             "': expected segv, abort, throw, overflow or segv-thread");
  }
  can.set_test_crash(code, after_s);
}

const BackendRegistrar backend_can_registrar("can", [](const BackendContext& context) {
  if (context.clock == ClockMode::stepped) {
    throw UsageError(
        "can: the drives on the bus run in real time; the stepped clock runs cycles faster than "
        "they answer. Use the realtime clock with --backend can.");
  }
  std::string path = context.can_path;
  if (const char* env = std::getenv("KR210_CAN_CONFIG");
      path.empty() && env != nullptr && *env != '\0') {
    path = env;
  }
  if (path.empty()) {
    path = config::default_can_config_path();
  }
  config::CanConfig bus = config::load_can_config(path);
  if (const auto it = context.options.find("can_interface"); it != context.options.end()) {
    bus.interface = it->second;
  }
  can_backend::CanHardwareOptions options;
  if (context.period_s > 0.0) {
    options.control_period = std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::duration<double>(context.period_s));
  }
  if (context.robot != nullptr) {
    // The drive-side software limits (0x607D) and the start-up check of absolute encoders.
    options.have_joint_limits = true;
    for (int j = 0; j < hal::kNumJoints; ++j) {
      options.joint_lower_rad[static_cast<std::size_t>(j)] =
          context.robot->model.limits.lower_rad[j];
      options.joint_upper_rad[static_cast<std::size_t>(j)] =
          context.robot->model.limits.upper_rad[j];
    }
  }
  if (const auto it = context.options.find("can_gripper"); it != context.options.end()) {
    if (it->second == "ideal") {
      options.gripper = can_backend::CanGripper::ideal;
    } else if (it->second != "none") {
      throw UsageError("can: option can_gripper is '" + it->second + "', allowed: none, ideal");
    }
  }
  auto can = std::make_unique<can_backend::CanHardware>(std::move(bus), options);
  apply_test_crash(*can);
  return std::unique_ptr<hal::HardwareInterface>(std::move(can));
});

}  // namespace
}  // namespace kr210::cli
