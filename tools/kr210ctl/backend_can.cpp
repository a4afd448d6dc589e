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

namespace kr210::cli {
namespace {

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
  return std::unique_ptr<hal::HardwareInterface>(
      std::make_unique<can_backend::CanHardware>(std::move(bus), options));
});

}  // namespace
}  // namespace kr210::cli
