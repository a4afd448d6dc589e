// The "loopback" backend: an ideal machine whose state follows the command (hal/loopback.hpp).
// Options: initial_q = "q1,q2,q3,q4,q5,q6" [rad] (default all zero).
#include "backend_registry.hpp"
#include "command.hpp"
#include "kr210/hal/loopback.hpp"

#include <sstream>
#include <stdexcept>

namespace kr210::cli {
namespace {

hal::JointVector initial_position(const BackendContext& context) {
  hal::JointVector q = hal::JointVector::Zero();
  const auto it = context.options.find("initial_q");
  if (it == context.options.end()) {
    return q;
  }
  std::istringstream in(it->second);
  std::string item;
  int i = 0;
  while (std::getline(in, item, ',')) {
    if (i >= hal::kNumJoints) {
      throw UsageError("loopback: initial_q needs 6 values, got more: " + it->second);
    }
    q[i++] = std::stod(item);
  }
  if (i != hal::kNumJoints) {
    throw UsageError("loopback: initial_q needs 6 values: " + it->second);
  }
  return q;
}

const BackendRegistrar backend_loopback_registrar("loopback", [](const BackendContext& context) {
  auto hw = std::make_unique<hal::LoopbackHardware>(initial_position(context));
  if (context.robot != nullptr) {
    const auto& g = context.robot->gripper;
    hw->set_gripper_range(g.gap_at_zero_m - 2.0 * g.open_command_m,
                          g.gap_at_zero_m - 2.0 * g.close_command_m);
  }
  return std::unique_ptr<hal::HardwareInterface>(std::move(hw));
});

}  // namespace
}  // namespace kr210::cli
