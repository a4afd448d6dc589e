#pragma once
/// The controller configuration (config/controller.yaml): backend, loop rate, real-time set-up,
/// overrun policy, safety bounds and telemetry. Loading is set-up code: it allocates and throws
/// ConfigError naming file, key, line and column.

#include <cstdint>
#include <string>

namespace kr210::config {

struct RealtimeConfig {
  bool lock_memory = true;  ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  int fifo_priority = 80;   ///< SCHED_FIFO priority 1..99; 0 keeps SCHED_OTHER
  int cpu = -1;             ///< CPU to pin the control thread to; -1 leaves it free
  /// Stack touched before the first cycle, 0 .. 1 MiB (it lives on the control thread's stack).
  std::int64_t prefault_stack_bytes = 256 * 1024;
};

struct OverrunConfig {
  /// This many overruns in a row latch a fault (1 = the first overrun is a fault).
  int max_consecutive = 50;
};

struct SafetyConfig {
  double following_error_rad = 0.05;  ///< |measured - last command| bound, every joint
  int feedback_timeout_cycles = 10;   ///< feedback older than this many periods is stale
  double position_margin_rad = 1e-6;  ///< tolerance on the position limits (rounding)
  double velocity_factor = 1.05;      ///< commanded velocity may reach factor * limit
  double acceleration_factor = 1.5;   ///< commanded acceleration may reach factor * limit
};

/// Largest telemetry.ring_capacity: 262144 records of about 400 bytes, 105 MB (262 s of slack at
/// 1 kHz); the ring is allocated only when telemetry is enabled.
inline constexpr std::int64_t kMaxTelemetryRingCapacity = std::int64_t{1} << 18;

/// enabled and path are set by the program (the commands' --telemetry FILE), never by the file.
struct TelemetryConfig {
  bool enabled = true;
  std::string path = "telemetry.csv";  ///< relative paths are relative to the working directory
  /// Records buffered between the control thread and the writer (power of two; at 1 kHz 16384
  /// is 16 s of slack before the writer would fall behind).
  std::int64_t ring_capacity = 16384;
};

struct StatsConfig {
  /// Upper end [us] of the fixed-bin latency histogram printed with the statistics.
  std::int64_t histogram_max_us = 2000;
  std::int64_t histogram_bin_us = 10;
};

struct ControllerConfig {
  std::string backend = "sim";  ///< sim | can | loopback
  double rate_hz = 1000.0;      ///< 100 .. 4000
  RealtimeConfig realtime;
  OverrunConfig overrun;
  SafetyConfig safety;
  TelemetryConfig telemetry;
  StatsConfig stats;
  /// Hold on the brakes (engage, then disable the drives) after this standstill [s]; 0 = as the
  /// backend asks (can.yaml hold_with_brake / hold_after_s reach the controller through
  /// hal::HardwareInterface::hold_after_s()). Set in code, not read from controller.yaml.
  double hold_after_s = 0.0;

  [[nodiscard]] double period_s() const noexcept { return 1.0 / rate_hz; }
  [[nodiscard]] std::int64_t period_ns() const noexcept {
    return static_cast<std::int64_t>(1e9 / rate_hz + 0.5);
  }
};

/// Loads and validates a controller file (throws ConfigError naming file, key, line, column).
/// Every key is optional (defaults above); unknown keys are errors.
ControllerConfig load_controller(const std::string& path);
/// The same from YAML text; `name` stands for the file in messages.
ControllerConfig load_controller_from_string(const std::string& text, const std::string& name);
/// Path of the default controller file shipped in config/.
std::string default_controller_path();

}  // namespace kr210::config
