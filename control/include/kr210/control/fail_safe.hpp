#pragma once
/// kr210::control fail-safe: the process's signals and the crash stop, for every program that
/// drives hardware through a Controller (the CLI's run, pick-place and serve, and library users).
///
///   SIGINT, SIGTERM, SIGHUP  a stop request (stop_signal_received(), rt_setup.hpp): the program
///                  makes the controlled stop (Controller::shutdown), disables, finishes its
///                  telemetry and exits as it documents.
///   SIGPIPE        ignored: a write to a closed pipe or log fails with EPIPE, and the run goes on
///                  to its controlled stop (output lost, never the stop).
///   SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT (any thread; an exception escaping the control
///                  thread ends in SIGABRT): the crash stop, on an alternate signal stack so that
///                  a stack overflow runs it too: every armed backend's
///                  hal::HardwareInterface::emergency_stop() (it halts the backend's cycle before
///                  it sends anything, so the loop cannot re-enable a drive), one line on stderr,
///                  _exit(1). Async-signal-safe throughout.
///
/// A Controller arms its backend at activate() and disarms it at the end of shutdown(); the
/// control thread and every thread that called install_signal_stack() have their own alternate
/// stack. Without install_fail_safe(), Controller::activate() still installs the crash handlers
/// where the program left those signals at their default action (stop signals stay the
/// program's business).

#include "kr210/hal/hardware.hpp"

namespace kr210::control {

/// All of the above, and an alternate signal stack for the calling thread. Call once from main
/// (the set-up thread) before other threads start; idempotent.
void install_fail_safe();

/// Only the crash handlers (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT), on signals still at their
/// default action unless `force`; idempotent.
void install_crash_handlers(bool force = true);

/// An alternate signal stack for the calling thread (freed when the thread ends); idempotent.
/// Threads that can fault while the drives are enabled call it first (the control thread does).
void install_signal_stack();

/// The backends the crash stop stops (at most kMaxArmed at once; any thread).
inline constexpr int kMaxArmed = 8;
/// False when kMaxArmed backends are armed already.
bool arm_crash_stop(hal::HardwareInterface& hardware) noexcept;
void disarm_crash_stop(hal::HardwareInterface& hardware) noexcept;

}  // namespace kr210::control
