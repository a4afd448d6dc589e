#pragma once
// When the controller holds the arm on its brakes (can.yaml hold_with_brake): after the command
// has stood still for hold_after_s with nothing queued it asks the backend to engage the brakes
// and disable the drives; a motion that arrives meanwhile waits until the backend has enabled and
// released again. Control thread only: noexcept, no allocation.
#include "kr210/hal/hardware.hpp"

namespace kr210::control::detail {

class StandstillHold {
 public:
  enum class Request : std::uint8_t { none, hold, release };

  /// Set-up: hold after `after_s` of standstill; 0 turns holding off.
  void configure(double after_s) noexcept {
    after_s_ = after_s;
    reset();
  }
  void reset() noexcept {
    still_since_s_ = -1.0;
    hold_requested_ = false;
  }
  [[nodiscard]] bool enabled() const noexcept { return after_s_ > 0.0; }
  [[nodiscard]] double after_s() const noexcept { return after_s_; }
  /// A hold was asked for and no release since: motions must wait for the release.
  [[nodiscard]] bool hold_requested() const noexcept { return hold_requested_; }

  /// One cycle at loop time `t_s`. `still`: no motion running or stopping, the command at rest,
  /// no fault. `motion_waiting`: a motion (or a stream) wants the arm. Returns what to ask of the
  /// backend this cycle.
  [[nodiscard]] Request update(double t_s, bool still, bool motion_waiting,
                               hal::HoldState state) noexcept;

 private:
  double after_s_ = 0.0;
  double still_since_s_ = -1.0;  // < 0: not standing still
  bool hold_requested_ = false;
};

}  // namespace kr210::control::detail
