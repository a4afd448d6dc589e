#pragma once
/// Backend factories of the `kr210ctl` executable, chosen by name (`backend:` in the controller
/// config, or --backend). Only tools/ knows the concrete backends: each registers itself from its
/// own backend_<name>.cpp with a file-scope `BackendRegistrar`.

#include "kr210/config/robot.hpp"
#include "kr210/hal/hardware.hpp"

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace kr210::cli {

enum class ClockMode { stepped, realtime };

/// What a backend may need to build itself. Paths are empty where the command has none.
struct BackendContext {
  const config::RobotConfig* robot = nullptr;
  std::string scene_path;  ///< config/scene.yaml (sim)
  std::string can_path;    ///< config/can.yaml (can)
  ClockMode clock = ClockMode::stepped;
  double period_s = 0.001;  ///< control period
  /// Free-form options a command passes to a backend ("target_xyz", "gripper_force", ...).
  std::map<std::string, std::string> options;
};

using BackendFactory =
    std::function<std::unique_ptr<hal::HardwareInterface>(const BackendContext& context)>;

std::map<std::string, BackendFactory>& backend_registry();

struct BackendRegistrar {
  BackendRegistrar(const std::string& name, BackendFactory factory) {
    backend_registry()[name] = std::move(factory);
  }
};

/// Backends that clock the loop themselves (hal::HardwareInterface::paced_period, e.g. rsi)
/// name the loop rate they impose, registered beside their factory.
std::map<std::string, std::function<double()>>& backend_rates();
/// The rate [Hz] the named backend imposes on the loop, or `fallback` (the controller file's)
/// when it keeps the fixed-rate loop. May read the backend's configuration file (throws).
double backend_rate_hz(const std::string& name, double fallback);

/// Builds the named backend; throws UsageError naming the known backends if unknown (a bad
/// --backend or `backend:` value is bad input).
std::unique_ptr<hal::HardwareInterface> make_backend(const std::string& name,
                                                     const BackendContext& context);

}  // namespace kr210::cli
