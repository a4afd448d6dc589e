// The drive emulator's CiA 402 side: statusword, power state machine, injected faults and the
// axis model (cyclic synchronous position: first-order lag under a velocity limit).
#include "emulator_internal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace kr210::can_backend {
namespace {
using canopen::NmtState;
using canopen::SdoAbort;
using cia402::State;
using namespace emulator_detail;  // NOLINT: the emulator's shared helpers
}  // namespace

// ---- State -------------------------------------------------------------------------------------

std::uint16_t DriveEmulator::statusword() const noexcept {
  std::uint16_t sw = cia402::encode_state(state_);
  sw |= cia402::sw::kRemote;
  if (state_ == State::operation_enabled) {
    sw |= cia402::sw::kModeSpecific12;  // CSP: the drive follows the target
    if (std::abs(target_ - position_) <= config_.axis.target_window_counts) {
      sw |= cia402::sw::kTargetReached;
    }
  }
  return commissioning_statusword(sw);
}

std::int32_t DriveEmulator::position_counts() const noexcept {
  return saturate_i32(position_);
}

std::int32_t DriveEmulator::target_counts() const noexcept {
  return saturate_i32(target_);
}

void DriveEmulator::update_objects() noexcept {
  (void)od_.set(cia402::kObjStatusword, 0, statusword());
  (void)od_.set(cia402::kObjPositionActual, 0, static_cast<std::uint32_t>(position_counts()));
  (void)od_.set(cia402::kObjVelocityActual, 0, static_cast<std::uint32_t>(saturate_i32(velocity_)));
  (void)od_.set(cia402::kObjModesDisplay, 0, od_.get(cia402::kObjModesOfOperation, 0));
}

void DriveEmulator::enter_state(State s) noexcept {
  if (s == State::operation_enabled && state_ != State::operation_enabled) {
    target_ = position_;  // hold where we are: no jump on enable
  }
  if (s != State::operation_enabled) {
    velocity_ = 0.0;
  }
  if (s == State::operation_enabled && !enabled_at_) {
    enabled_at_ = now_;
  }
  state_ = s;
  update_objects();
}

void DriveEmulator::apply_controlword(std::uint16_t controlword) noexcept {
  State next = cia402::drive_transition(state_, controlword, last_controlword_);
  if (config_.faults.refuse_enable && state_ == State::switch_on_disabled &&
      next == State::ready_to_switch_on) {
    next = State::switch_on_disabled;
  }
  if (sto_blocks(state_, next)) {
    next = state_;  // no torque with STO active: Switched on is as far as it goes
  }
  const std::uint16_t previous = last_controlword_;
  last_controlword_ = controlword;
  (void)od_.set(cia402::kObjControlword, 0, controlword);
  if (state_ == State::fault && next == State::switch_on_disabled) {
    (void)od_.set(cia402::kObjErrorCode, 0, 0);
    (void)od_.set(0x1001, 0, 0);
    send_emcy(kEmcyErrorReset, 0);
  }
  if (next != state_) {
    enter_state(next);
  }
  on_commissioning_controlword(controlword, previous);
}

void DriveEmulator::inject_fault(Duration /*now*/) noexcept {
  fault_fired_ = true;
  if (state_ == State::fault || state_ == State::fault_reaction_active) {
    return;
  }
  const std::uint16_t code = config_.faults.fault_error_code;
  const std::uint8_t reg = error_register_for(code);
  (void)od_.set(cia402::kObjErrorCode, 0, code);
  (void)od_.set(0x1001, 0, reg);
  enter_state(State::fault_reaction_active);
  send_emcy(code, reg);
}

void DriveEmulator::step_axis(double dt_s) noexcept {
  if (step_commissioning(dt_s)) {
    return;
  }
  if (state_ != State::operation_enabled || dt_s <= 0.0) {
    velocity_ = 0.0;
    if (state_ != State::operation_enabled) {
      target_ = position_;
    }
    return;
  }
  const double error = target_ - position_;
  const double tau = config_.axis.time_constant_s;
  double v = tau > 0.0 ? error / tau : error / dt_s;
  const double vmax = config_.axis.max_velocity_counts_s;
  v = std::clamp(v, -vmax, vmax);
  if (std::abs(v * dt_s) > std::abs(error)) {
    v = error / dt_s;  // never overshoot within one step
  }
  position_ += v * dt_s;
  velocity_ = v;
}

}  // namespace kr210::can_backend
