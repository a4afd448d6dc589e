// The emulated drive's commissioning side: identity and supported modes as configured, the Safe
// Torque Off input, homing (mode 6), the software position limits (0x607D) and the following
// error window (0x6065 / 0x6066). Called from the state machine, the axis step and the SDO server.
#include "emulator_internal.hpp"

#include <algorithm>
#include <cmath>

namespace kr210::can_backend {
namespace {
using canopen::SdoAbort;
using cia402::State;
using od::Access;
using namespace emulator_detail;  // NOLINT: the emulator's shared helpers

constexpr std::uint16_t kObjSoftwareLimit = 0x607D;
constexpr std::uint16_t kObjFollowingWindow = 0x6065;
constexpr std::uint16_t kObjFollowingTimeout = 0x6066;
constexpr std::uint16_t kObjHomeOffset = 0x607C;
constexpr std::uint16_t kObjHomingMethod = 0x6098;
constexpr std::uint16_t kObjHomingSpeeds = 0x6099;
constexpr std::uint16_t kObjHomingAcceleration = 0x609A;
constexpr std::uint16_t kObjDigitalInputs = 0x60FD;
constexpr std::uint16_t kEmcyFollowingError = 0x8611;
constexpr std::int8_t kModeHoming = 6;
constexpr std::uint16_t kCwHomingStart = 1u << 4;
constexpr std::uint16_t kSwHomingAttained = 1u << 12;
constexpr std::uint16_t kSwHomingError = 1u << 13;

[[nodiscard]] bool emulated_homing_method(std::int8_t m) noexcept {
  return m == 17 || m == 18 || m == 35 || m == 37;
}
}  // namespace

void DriveEmulator::add_commissioning_objects() {
  const CommissioningModel& c = config_.commissioning;
  // The identity and the supported modes are the DriveIdentity's (drive_emulator.cpp).
  auto add = [this](std::uint16_t index, std::uint8_t sub, std::uint8_t size, Access access,
                    bool is_signed, std::int64_t min, std::int64_t max, std::uint32_t value,
                    bool mappable = false) {
    if (od_.find(index, sub) == nullptr) {
      od_.add(od::Entry{index, sub, size, access, is_signed, mappable, min, max, value});
    } else {
      (void)od_.set(index, sub, value);
    }
  };
  constexpr std::int64_t kU32 = 0xFFFFFFFFLL;
  constexpr std::int64_t kI32Min = -2147483648LL;
  constexpr std::int64_t kI32Max = 2147483647LL;
  // The drive-side safety layer: 0 / 0 limits and an all-ones window mean "off" until written.
  add(kObjSoftwareLimit, 0, 1, Access::const_, false, 0, 0xFF, 2);
  add(kObjSoftwareLimit, 1, 4, Access::rw, true, kI32Min, kI32Max, 0);
  add(kObjSoftwareLimit, 2, 4, Access::rw, true, kI32Min, kI32Max, 0);
  add(kObjFollowingWindow, 0, 4, Access::rw, false, 0, kU32, 0xFFFFFFFFu);
  add(kObjFollowingTimeout, 0, 2, Access::rw, false, 0, 0xFFFF, 0);
  // Homing.
  add(kObjHomeOffset, 0, 4, Access::rw, true, kI32Min, kI32Max, 0);
  add(kObjHomingMethod, 0, 1, Access::rw, true, -128, 127, 37);
  add(kObjHomingSpeeds, 0, 1, Access::const_, false, 0, 0xFF, 2);
  add(kObjHomingSpeeds, 1, 4, Access::rw, false, 0, kU32, 0);
  add(kObjHomingSpeeds, 2, 4, Access::rw, false, 0, kU32, 0);
  add(kObjHomingAcceleration, 0, 4, Access::rw, false, 0, kU32, 0);
  // Two vendor objects for set-up lists: 0x2100 a parameter (rw, u16 0..10000, e.g. a brake
  // delay [ms]), 0x2101 a read-only one (a firmware build number).
  add(0x2100, 0, 2, Access::rw, false, 0, 10000, 100);
  add(0x2101, 0, 4, Access::ro, false, 0, kU32, 0x20261217u);
  // Digital inputs: bit 3 (interlock) shows the STO input.
  add(kObjDigitalInputs, 0, 4, Access::ro, false, 0, kU32, c.sto ? kStoInputBit : 0u, true);
  // Digital outputs (bit 0 the brake, 1 = engage) and the brake's state as the drive sees it.
  add(kObjDigitalOutputs, 0, 1, Access::const_, false, 0, 0xFF, 2);
  add(kObjDigitalOutputs, 1, 4, Access::rw, false, 0, kU32, c.master_brake ? kBrakeOutputBit : 0u,
      true);
  add(kObjDigitalOutputs, 2, 4, Access::rw, false, 0, kU32, kBrakeOutputBit);
  add(kObjBrakeOpen, 0, 1, Access::ro, false, 0, 1, c.master_brake || c.drive_brake ? 0u : 1u,
      true);
}

bool DriveEmulator::brake_open() const noexcept {
  const CommissioningModel& c = config_.commissioning;
  if (c.master_brake) {
    return !master_brake_closed_;
  }
  return !c.drive_brake || brake_open_;
}

void DriveEmulator::update_master_brake() noexcept {
  if (!config_.commissioning.master_brake) {
    return;
  }
  // The output engages the brake; so does a power stage that is not enabled (its wiring).
  const bool engage =
      (od_.get(kObjDigitalOutputs, 1) & kBrakeOutputBit) != 0 || state_ != State::operation_enabled;
  if (engage != master_brake_closing_) {
    master_brake_closing_ = engage;
    master_brake_at_ =
        now_ + std::chrono::milliseconds(engage ? config_.commissioning.brake_engage_ms
                                                : config_.commissioning.brake_release_ms);
  }
  if (master_brake_closed_ != master_brake_closing_ && now_ >= master_brake_at_) {
    master_brake_closed_ = master_brake_closing_;
    ++(master_brake_closed_ ? counters_.brake_engagements : counters_.brake_releases);
  }
  (void)od_.set(kObjBrakeOpen, 0, master_brake_closed_ ? 0u : 1u);
}

bool DriveEmulator::sto_blocks(State from, State next) const noexcept {
  return config_.commissioning.sto && from == State::switched_on &&
         next == State::operation_enabled;
}

SdoAbort DriveEmulator::commissioning_sdo_check(const canopen::SdoMessage& m) const noexcept {
  if (m.index == kObjHomingMethod && m.sub == 0 && m.size == 1 &&
      !emulated_homing_method(static_cast<std::int8_t>(m.value))) {
    return SdoAbort::value_range;  // methods 17, 18, 35 and 37 are emulated
  }
  return SdoAbort::none;
}

void DriveEmulator::on_commissioning_controlword(std::uint16_t controlword,
                                                 std::uint16_t previous) noexcept {
  const bool homing_mode =
      static_cast<std::int8_t>(od_.get(cia402::kObjModesOfOperation, 0)) == kModeHoming;
  if (!homing_mode || state_ != State::operation_enabled) {
    return;
  }
  if ((controlword & kCwHomingStart) != 0 && (previous & kCwHomingStart) == 0) {
    homing_ = HomingRun{};
    homing_.active = true;
    homing_.method = static_cast<std::int8_t>(od_.get(kObjHomingMethod, 0));
    homing_.start_counts = position_;
  } else if ((controlword & kCwHomingStart) == 0 && homing_.active) {
    homing_.active = false;  // stopped before it finished: neither attained nor error
  }
}

std::uint16_t DriveEmulator::commissioning_statusword(std::uint16_t sw) const noexcept {
  if (state_ != State::operation_enabled) {
    return sw;
  }
  const bool homing_mode =
      static_cast<std::int8_t>(od_.get(cia402::kObjModesOfOperation, 0)) == kModeHoming;
  if (homing_mode) {
    // Mode 6: bit 10 target reached (stopped), 12 homing attained, 13 homing error.
    sw = static_cast<std::uint16_t>(
        sw & ~(cia402::sw::kTargetReached | kSwHomingAttained | kSwHomingError));
    if (!homing_.active || homing_.attained || homing_.error) {
      sw |= cia402::sw::kTargetReached;
    }
    sw |= homing_.attained ? kSwHomingAttained : 0;
    sw |= homing_.error ? kSwHomingError : 0;
    return sw;
  }
  if (limit_active_) {
    sw |= cia402::sw::kInternalLimit;
  }
  if (following_error_since_) {
    sw |= cia402::sw::kModeSpecific13;  // CSP: following error
  }
  return sw;
}

bool DriveEmulator::step_commissioning(double dt_s) noexcept {
  update_master_brake();
  const bool homing_mode =
      static_cast<std::int8_t>(od_.get(cia402::kObjModesOfOperation, 0)) == kModeHoming;
  if (state_ != State::operation_enabled) {
    homing_.active = false;
    following_error_since_.reset();
    brake_open_ = false;  // a drive-managed brake closes on leaving Operation enabled
    brake_opens_at_.reset();
    if (config_.commissioning.drive_brake) {
      (void)od_.set(kObjBrakeOpen, 0, 0u);
    }
    return false;
  }
  const CommissioningModel& c = config_.commissioning;
  if (c.drive_brake && !brake_open_) {
    if (!brake_opens_at_) {
      brake_opens_at_ = now_ + std::chrono::milliseconds(c.brake_release_ms);
    }
    if (now_ < *brake_opens_at_) {
      velocity_ = 0.0;
      target_ = position_;  // the brake still holds: the setpoint is ignored
      return true;
    }
    brake_open_ = true;
    (void)od_.set(kObjBrakeOpen, 0, 1u);
  }
  if (homing_mode) {
    velocity_ = 0.0;
    target_ = position_;
    if (!homing_.active || homing_.attained || homing_.error) {
      return true;
    }
    const auto offset = static_cast<double>(static_cast<std::int32_t>(od_.get(kObjHomeOffset, 0)));
    if (homing_.method == 35 || homing_.method == 37) {
      position_ = offset;  // the current position is home
      target_ = position_;
      homing_.attained = true;
      return true;
    }
    // 17 / 18: search the negative / positive limit switch at the search speed; the switch is
    // home_switch_distance_counts away from where the search started.
    const double speed = static_cast<double>(od_.get(kObjHomingSpeeds, 1));
    if (speed <= 0.0) {
      homing_.error = true;
      return true;
    }
    const double dir = homing_.method == 17 ? -1.0 : 1.0;
    position_ += dir * speed * dt_s;
    velocity_ = dir * speed;
    if (std::abs(position_ - homing_.start_counts) >= config_.commissioning.home_switch_distance) {
      position_ = offset;
      velocity_ = 0.0;
      homing_.attained = true;
    }
    target_ = position_;
    return true;
  }
  // CSP: the software position limits bound the target (statusword bit 11 while they do).
  const auto lo = static_cast<double>(static_cast<std::int32_t>(od_.get(kObjSoftwareLimit, 1)));
  const auto hi = static_cast<double>(static_cast<std::int32_t>(od_.get(kObjSoftwareLimit, 2)));
  limit_active_ = false;
  if (lo < hi && (target_ < lo || target_ > hi)) {
    target_ = std::clamp(target_, lo, hi);
    limit_active_ = true;
  }
  // The following error window: the distance to the target beyond it for longer than the time
  // out is a fault (EMCY 0x8611).
  const std::uint32_t window = od_.get(kObjFollowingWindow, 0);
  if (window != 0xFFFFFFFFu && std::abs(target_ - position_) > static_cast<double>(window)) {
    if (!following_error_since_) {
      following_error_since_ = now_;
    }
    const auto timeout = std::chrono::milliseconds(od_.get(kObjFollowingTimeout, 0));
    if (now_ - *following_error_since_ > timeout) {
      following_error_since_.reset();
      const std::uint8_t reg = error_register_for(kEmcyFollowingError);
      (void)od_.set(cia402::kObjErrorCode, 0, kEmcyFollowingError);
      (void)od_.set(0x1001, 0, reg);
      enter_state(State::fault_reaction_active);
      send_emcy(kEmcyFollowingError, reg);
      return true;
    }
  } else {
    following_error_since_.reset();
  }
  (void)dt_s;
  if (c.master_brake && master_brake_closed_) {
    // The closed brake holds the axis where it is, whatever the target says.
    velocity_ = 0.0;
    if (std::abs(target_ - position_) > static_cast<double>(config_.axis.target_window_counts)) {
      ++counters_.setpoints_against_brake;
    }
    return true;
  }
  return false;
}

}  // namespace kr210::can_backend
