#pragma once
// kr210::cli::FailSafe: signal and crash handling for the commands that drive hardware (`run`,
// `pick-place`). One instance per command, alive for the whole run.
//
//   SIGINT, SIGTERM   a stop request (control::stop_signal_received()); the command makes a
//                     controlled stop, deactivates the drives and finishes its telemetry.
//   SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT (any thread; an exception escaping the control
//                     thread ends in SIGABRT): the armed `can` backend sends every drive quick
//                     stop and a SYNC, 50 ms later disable voltage and NMT pre-operational, all
//                     async-signal-safe on the already open socket; one line on stderr; exit 1.
//                     If even that cannot run (a stack overflow), the drives' own watchdog of the
//                     master's heartbeat stops them (can.yaml drive_heartbeat_consumer_ms).
//   KR210_TEST_CRASH  test only: "segv", "abort" or "throw", optionally "@SECONDS" (default 0.5):
//                     the `can` backend's write() on the control thread crashes that long after
//                     activation (tests/can_backend/failsafe_vcan_test.cpp).
#include "kr210/hal/hardware.hpp"

namespace kr210::cli {

class FailSafe {
 public:
  /// Installs the handlers (set-up thread, before any other thread starts).
  FailSafe();
  ~FailSafe();
  FailSafe(const FailSafe&) = delete;
  FailSafe& operator=(const FailSafe&) = delete;

  /// Disarms when it goes out of scope: declare it after the backend it guards.
  class Armed {
   public:
    explicit Armed(FailSafe& owner) : owner_(&owner) {}
    ~Armed() { owner_->disarm(); }
    Armed(const Armed&) = delete;
    Armed& operator=(const Armed&) = delete;

   private:
    FailSafe* owner_;
  };

  /// The backend whose drives a crash must stop (only `can` has any), until the returned guard
  /// ends. Applies KR210_TEST_CRASH to it (throws std::runtime_error on a bad value).
  [[nodiscard]] Armed arm(hal::HardwareInterface& hardware);
  void disarm() noexcept;
};

}  // namespace kr210::cli
