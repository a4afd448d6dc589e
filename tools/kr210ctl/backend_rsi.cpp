// The "rsi" backend: a KUKA KR C4 with RobotSensorInterface clocks the loop over UDP
// (rsi_backend/rsi_hardware.hpp), configured from the file the environment variable
// KR210_RSI_CONFIG names, else config/rsi.yaml. The loop runs at the RSI cycle (4 or 12 ms),
// whatever the controller file's rate_hz says. The gripper has no I/O over RSI: its actions are
// reported (counted, logged at the end) and done at once. Options: rsi_port = N (overrides
// listen.port).
#include "backend_registry.hpp"
#include "command.hpp"
#include "kr210/config/rsi.hpp"
#include "kr210/rsi_backend/rsi_hardware.hpp"

#include <spdlog/spdlog.h>

#include <cstdlib>

namespace kr210::cli {
namespace {

std::string rsi_config_path() {
  if (const char* env = std::getenv("KR210_RSI_CONFIG"); env != nullptr && *env != '\0') {
    return env;
  }
  return config::default_rsi_config_path();
}

/// Logs the wire counters when the correction phase ends (set-up thread).
class LoggedRsi final : public rsi::RsiHardware {
 public:
  using rsi::RsiHardware::RsiHardware;
  hal::Status deactivate() override {
    hal::Status status = rsi::RsiHardware::deactivate();
    const rsi::RsiCounters c = counters();
    spdlog::info(
        "rsi: packets {} replies {} missed {} late {} malformed {} duplicates {} Delay {} "
        "(grew {} times) refused corrections {} gripper actions {} (reported only: no gripper "
        "I/O over RSI)",
        c.packets, c.replies, c.missed, c.late, c.malformed, c.duplicates, c.krc_delay,
        c.delay_increases, c.refused, c.gripper_actions);
    return status;
  }
};

const BackendRegistrar backend_rsi_registrar("rsi", [](const BackendContext& context) {
  if (context.clock == ClockMode::stepped) {
    throw UsageError(
        "rsi: the KR C4 keeps the clock; the stepped clock cannot answer it. Use the realtime "
        "clock with --backend rsi.");
  }
  config::RsiConfig rsi = config::load_rsi_config(rsi_config_path());
  if (const auto it = context.options.find("rsi_port"); it != context.options.end()) {
    rsi.listen_port = std::stoi(it->second);
  }
  return std::unique_ptr<hal::HardwareInterface>(std::make_unique<LoggedRsi>(std::move(rsi)));
});

const bool backend_rsi_rate = [] {
  backend_rates()["rsi"] = [] {
    return 1000.0 / config::load_rsi_config(rsi_config_path()).cycle_ms;
  };
  return true;
}();

}  // namespace
}  // namespace kr210::cli
