#pragma once
// Internal to can_backend/src: what the parts of CanHardware share (can_hardware.cpp: set-up of the
// object and statistics; can_bringup.cpp: configure, activate, deactivate; can_cyclic.cpp: read and
// write; can_faults.cpp: the fault reactions).
#include "kr210/can_backend/can_hardware.hpp"

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>

namespace kr210::can_backend::detail {

using Clock = std::chrono::steady_clock;

inline constexpr std::uint32_t kPdoInvalid = 0x80000000u;  // COB-ID bit 31: PDO not valid
inline constexpr std::uint16_t kObjDeviceType = 0x1000;
inline constexpr std::uint16_t kObjHeartbeatProducer = 0x1017;
inline constexpr std::uint16_t kObjHeartbeatConsumer = 0x1016;
inline constexpr std::uint8_t kModeCsp = 8;
inline constexpr std::uint32_t kSupportsCsp = 1u << 7;  // 0x6502 bit 7
inline constexpr int kMaxFramesPerDrain = 512;          // bounds the time one read spends draining
inline constexpr std::uint16_t kObjDigitalOutputs = 0x60FE;  // sub 1 physical outputs
inline constexpr std::uint32_t kBrakeEngage = 1u << 0;       // 0x60FE sub 1 bit 0 (CiA 402)
/// The loop-independent clock the cycle's brake timing and state machines run on.
[[nodiscard]] inline hal::Duration steady_now() noexcept {
  return std::chrono::duration_cast<hal::Duration>(Clock::now().time_since_epoch());
}

[[nodiscard]] std::string hex(std::uint32_t value, int digits);
[[nodiscard]] std::string object_name(std::uint16_t index, std::uint8_t sub);
[[nodiscard]] const char* abort_text(std::uint32_t code);
[[nodiscard]] const char* nmt_text(canopen::NmtState s) noexcept;
[[nodiscard]] std::uint32_t size_mask(std::uint8_t size);
[[nodiscard]] hal::DriveStatus drive_status(cia402::State s) noexcept;
/// 0x60C2: the period as value * 10^exponent s (throws when rate_hz has no such period).
[[nodiscard]] std::pair<std::uint8_t, std::int8_t> interpolation_period(double rate_hz);

}  // namespace kr210::can_backend::detail

namespace kr210::can_backend {

/// Marks a thread inside a cycle that sends (write, setup_cycle) for emergency_stop().
class CanHardware::Sending {
 public:
  explicit Sending(CanHardware& hw) noexcept : hw_(hw) {
    hw_.sending_.fetch_add(1, std::memory_order_seq_cst);
  }
  ~Sending() { hw_.sending_.fetch_sub(1, std::memory_order_seq_cst); }
  Sending(const Sending&) = delete;
  Sending& operator=(const Sending&) = delete;

 private:
  CanHardware& hw_;
};

template <typename... Args>
void CanHardware::latch(CanFault fault, int joint, const char* format, Args... args) noexcept {
  if (fault_ != CanFault::none) {
    return;  // the first reason is the one that counts
  }
  fault_ = fault;
  fault_joint_ = joint;
  set_error(format, args...);
}

}  // namespace kr210::can_backend
