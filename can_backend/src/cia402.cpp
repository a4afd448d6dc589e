// CiA 402 power state machine: statusword decoding, drive-side transitions, master-side sequencing.
#include "kr210/can_backend/cia402.hpp"

namespace kr210::can_backend::cia402 {

const char* to_string(State s) noexcept {
  switch (s) {
    case State::not_ready_to_switch_on:
      return "not ready to switch on";
    case State::switch_on_disabled:
      return "switch on disabled";
    case State::ready_to_switch_on:
      return "ready to switch on";
    case State::switched_on:
      return "switched on";
    case State::operation_enabled:
      return "operation enabled";
    case State::quick_stop_active:
      return "quick stop active";
    case State::fault_reaction_active:
      return "fault reaction active";
    case State::fault:
      return "fault";
    case State::unknown:
      break;
  }
  return "unknown";
}

const char* to_string(Target t) noexcept {
  switch (t) {
    case Target::disabled:
      return "disabled";
    case Target::enabled:
      return "enabled";
    case Target::quick_stop:
      return "quick stop";
    case Target::fault_reset:
      return "fault reset";
    case Target::switched_on:
      return "switched on";
  }
  return "?";
}

const char* to_string(Progress p) noexcept {
  switch (p) {
    case Progress::in_progress:
      return "in progress";
    case Progress::reached:
      return "reached";
    case Progress::timed_out:
      return "timed out";
    case Progress::fault:
      return "fault";
  }
  return "?";
}

State decode_statusword(std::uint16_t statusword) noexcept {
  const unsigned m4f = statusword & 0x4Fu;
  const unsigned m6f = statusword & 0x6Fu;
  if (m4f == 0x00) {
    return State::not_ready_to_switch_on;
  }
  if (m4f == 0x40) {
    return State::switch_on_disabled;
  }
  if (m4f == 0x0F) {
    return State::fault_reaction_active;
  }
  if (m4f == 0x08) {
    return State::fault;
  }
  switch (m6f) {
    case 0x21:
      return State::ready_to_switch_on;
    case 0x23:
      return State::switched_on;
    case 0x27:
      return State::operation_enabled;
    case 0x07:
      return State::quick_stop_active;
    default:
      return State::unknown;
  }
}

std::uint16_t encode_state(State s) noexcept {
  switch (s) {
    case State::not_ready_to_switch_on:
      return 0x0000;
    case State::switch_on_disabled:
      return 0x0040;
    case State::ready_to_switch_on:
      return 0x0031;
    case State::switched_on:
      return 0x0033;
    case State::operation_enabled:
      return 0x0037;
    case State::quick_stop_active:
      return 0x0017;
    case State::fault_reaction_active:
      return 0x001F;
    case State::fault:
      return 0x0008;
    case State::unknown:
      break;
  }
  return 0x004F;  // matches no row of the table
}

namespace {
// Controlword command patterns (CiA 402 table; x = don't care).
[[nodiscard]] bool is_disable_voltage(std::uint16_t c) noexcept {
  return (c & cw::kEnableVoltageBit) == 0;  // xxxx xx0x
}
[[nodiscard]] bool is_quick_stop(std::uint16_t c) noexcept {
  return (c & 0x06u) == 0x02u;  // xxxx x01x
}
[[nodiscard]] bool is_shutdown(std::uint16_t c) noexcept {
  return (c & 0x07u) == 0x06u;  // xxxx x110
}
[[nodiscard]] bool is_switch_on(std::uint16_t c) noexcept {
  return (c & 0x0Fu) == 0x07u;  // xxxx 0111
}
[[nodiscard]] bool is_enable_operation(std::uint16_t c) noexcept {
  return (c & 0x0Fu) == 0x0Fu;  // xxxx 1111
}
}  // namespace

State drive_transition(State current, std::uint16_t controlword,
                       std::uint16_t previous_controlword) noexcept {
  if (current == State::fault) {
    const bool edge =
        (controlword & cw::kFaultResetBit) != 0 && (previous_controlword & cw::kFaultResetBit) == 0;
    return edge ? State::switch_on_disabled : State::fault;  // T15
  }
  switch (current) {
    case State::switch_on_disabled:
      return is_shutdown(controlword) ? State::ready_to_switch_on : current;  // T2
    case State::ready_to_switch_on:
      if (is_disable_voltage(controlword) || is_quick_stop(controlword)) {
        return State::switch_on_disabled;  // T7
      }
      // Switch on; "switch on + enable operation" (0x0F) also goes to switched on first, so each
      // step is one transition (the drive then needs 0x0F again for T4).
      if (is_switch_on(controlword) || is_enable_operation(controlword)) {
        return State::switched_on;  // T3
      }
      return current;
    case State::switched_on:
      if (is_disable_voltage(controlword) || is_quick_stop(controlword)) {
        return State::switch_on_disabled;  // T10
      }
      if (is_shutdown(controlword)) {
        return State::ready_to_switch_on;  // T6
      }
      if (is_enable_operation(controlword)) {
        return State::operation_enabled;  // T4
      }
      return current;
    case State::operation_enabled:
      if (is_disable_voltage(controlword)) {
        return State::switch_on_disabled;  // T9
      }
      if (is_quick_stop(controlword)) {
        return State::quick_stop_active;  // T11
      }
      if (is_shutdown(controlword)) {
        return State::ready_to_switch_on;  // T8
      }
      if (is_switch_on(controlword)) {
        return State::switched_on;  // T5
      }
      return current;
    case State::quick_stop_active:
      if (is_disable_voltage(controlword)) {
        return State::switch_on_disabled;  // T12
      }
      if (is_enable_operation(controlword)) {
        return State::operation_enabled;  // T16
      }
      return current;
    case State::not_ready_to_switch_on:
    case State::fault_reaction_active:
    case State::fault:
    case State::unknown:
      break;
  }
  return current;
}

void DriveStateMachine::request(Target target, Duration now) noexcept {
  target_ = target;
  since_ = now;
  timed_out_ = false;
  reset_sent_ = false;
  stuck_ = State::unknown;
}

DriveStateMachine::Step DriveStateMachine::update(std::uint16_t statusword, Duration now) noexcept {
  const State state = decode_statusword(statusword);
  if (state != state_) {
    // Any state change is progress: the timeout is per transition.
    state_ = state;
    since_ = now;
    timed_out_ = false;
  }

  Step step;
  step.state = state;
  const bool faulted = state == State::fault || state == State::fault_reaction_active;

  switch (target_) {
    case Target::enabled:
      switch (state) {
        case State::switch_on_disabled:
          step.controlword = cw::kShutdown;
          break;
        case State::ready_to_switch_on:
          step.controlword = cw::kSwitchOn;
          break;
        case State::switched_on:
          step.controlword = cw::kEnableOperation;
          break;
        case State::operation_enabled:
          step.controlword = cw::kEnableOperation;
          step.progress = Progress::reached;
          break;
        case State::quick_stop_active:
          // T16 depends on the drive's quick stop option code; going through switch on disabled
          // (T12) works on every drive.
          step.controlword = cw::kDisableVoltage;
          break;
        default:
          step.controlword = cw::kDisableVoltage;
          break;
      }
      break;
    case Target::switched_on:
      switch (state) {
        case State::switch_on_disabled:
          step.controlword = cw::kShutdown;
          break;
        case State::ready_to_switch_on:
        case State::operation_enabled:  // T5: disable operation
          step.controlword = cw::kSwitchOn;
          break;
        case State::switched_on:
          step.controlword = cw::kSwitchOn;
          step.progress = Progress::reached;
          break;
        default:
          step.controlword = cw::kDisableVoltage;
          break;
      }
      break;
    case Target::disabled:
      step.controlword = cw::kDisableVoltage;
      if (state == State::switch_on_disabled) {
        step.progress = Progress::reached;
      }
      break;
    case Target::quick_stop:
      step.controlword = cw::kQuickStop;
      if (state == State::quick_stop_active || state == State::switch_on_disabled) {
        step.progress = Progress::reached;
      }
      break;
    case Target::fault_reset:
      if (state == State::fault) {
        // The reset acts on the 0 -> 1 edge of bit 7: send 0 first if bit 7 was already high,
        // then hold it high until the drive leaves fault.
        step.controlword = (last_cw_ & cw::kFaultResetBit) != 0 && !reset_sent_
                               ? cw::kDisableVoltage
                               : cw::kFaultReset;
        reset_sent_ = step.controlword == cw::kFaultReset;
      } else {
        step.controlword = cw::kDisableVoltage;
        reset_sent_ = false;
        if (state == State::switch_on_disabled) {
          step.progress = Progress::reached;
        }
      }
      break;
  }

  if (faulted && target_ != Target::fault_reset) {
    step.progress = Progress::fault;
  } else if (step.progress == Progress::in_progress && now - since_ > timeout_) {
    timed_out_ = true;
    stuck_ = state;
  }
  if (timed_out_ && step.progress == Progress::in_progress) {
    step.progress = Progress::timed_out;
  }
  last_cw_ = step.controlword;
  return step;
}

}  // namespace kr210::can_backend::cia402
