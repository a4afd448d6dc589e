#pragma once
/// Best-effort real-time set-up of the control thread, and the stop signals.
///
/// apply_realtime_setup runs on the thread that is to become real-time, before its first cycle:
/// mlockall, SCHED_FIFO at the configured priority, CPU affinity, pre-faulted stack. Each step is
/// granted or refused (with the reason, e.g. EPERM and what to change); a refusal never stops the
/// controller, the report says what it got. Set-up code: allocates.

#include "kr210/config/controller.hpp"

#include <string>
#include <vector>

namespace kr210::control {

struct RtStep {
  std::string name;       ///< "mlockall", "SCHED_FIFO", "affinity", "prefault stack"
  bool requested = true;  ///< false: the configuration did not ask for it
  bool granted = false;
  std::string detail;  ///< what was asked, and why it was refused
};

struct RtReport {
  std::vector<RtStep> steps;
  /// Every requested step was granted.
  [[nodiscard]] bool all_granted() const noexcept;
};

/// Applies `config` to the calling thread (memory locking is process wide). Never throws for a
/// refused step.
RtReport apply_realtime_setup(const config::RealtimeConfig& config);

/// Logs each step with spdlog (info when granted, warn when refused).
void log_report(const RtReport& report);

/// SIGINT, SIGTERM and SIGHUP set a flag (async-signal-safe: the handler only stores an atomic)
/// instead of killing the process, so the caller can stop the arm, deactivate, finish telemetry
/// and exit 0; SIGPIPE is ignored (writes to a closed pipe fail with EPIPE instead). Call once
/// from main (set-up). The crash handlers: fail_safe.hpp.
void install_stop_signal_handlers();
/// The signal number received since the handlers were installed (or reset), 0 if none. Any thread.
[[nodiscard]] int stop_signal_received() noexcept;
void reset_stop_signal() noexcept;

}  // namespace kr210::control
