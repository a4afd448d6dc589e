// The standstill timer of hold_with_brake (standstill_hold.hpp).
#include "standstill_hold.hpp"

namespace kr210::control::detail {

StandstillHold::Request StandstillHold::update(double t_s, bool still, bool motion_waiting,
                                               hal::HoldState state) noexcept {
  if (!enabled()) {
    return Request::none;
  }
  if (motion_waiting) {
    still_since_s_ = -1.0;
    // Asked once: the backend enables and releases, and the motion starts once it is released.
    if (hold_requested_ || state != hal::HoldState::released) {
      hold_requested_ = false;
      return state == hal::HoldState::released ? Request::none : Request::release;
    }
    return Request::none;
  }
  if (!still) {
    still_since_s_ = -1.0;
    return Request::none;
  }
  if (still_since_s_ < 0.0) {
    still_since_s_ = t_s;
  }
  if (!hold_requested_ && state == hal::HoldState::released && t_s - still_since_s_ >= after_s_) {
    hold_requested_ = true;
    return Request::hold;
  }
  return Request::none;
}

}  // namespace kr210::control::detail
