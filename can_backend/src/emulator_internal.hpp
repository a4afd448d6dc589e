#pragma once
// Internal to the drive emulator (drive_emulator.cpp: set-up, NMT, PDOs, frames in and out;
// emulator_cia402.cpp: the CiA 402 state machine and the axis; emulator_sdo.cpp: the SDO server).
#include "kr210/can_backend/drive_emulator.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

namespace kr210::can_backend::emulator_detail {

inline constexpr std::uint32_t kCobInvalid = 0x80000000u;
inline constexpr std::uint16_t kEmcyRpdoLength = 0x8210;  // PDO not processed due to length error
inline constexpr std::uint16_t kEmcyErrorReset = 0x0000;
inline constexpr std::uint8_t kErrRegGeneric = 0x01;
inline constexpr std::uint8_t kErrRegCommunication = 0x10;

[[nodiscard]] inline bool is_pdo_object(std::uint16_t index) noexcept {
  return (index >= 0x1400 && index <= 0x1403) || (index >= 0x1600 && index <= 0x1603) ||
         (index >= 0x1800 && index <= 0x1803) || (index >= 0x1A00 && index <= 0x1A03);
}

[[nodiscard]] inline bool is_mapping_object(std::uint16_t index) noexcept {
  return (index >= 0x1600 && index <= 0x1603) || (index >= 0x1A00 && index <= 0x1A03);
}

// Error register bit of an error code's class (CiA 301: current, voltage, temperature).
[[nodiscard]] inline std::uint8_t error_register_for(std::uint16_t code) noexcept {
  switch (code >> 12) {
    case 0x2:
      return kErrRegGeneric | 0x02;
    case 0x3:
      return kErrRegGeneric | 0x04;
    case 0x4:
      return kErrRegGeneric | 0x08;
    case 0x8:
      return kErrRegGeneric | kErrRegCommunication;
    default:
      return kErrRegGeneric;
  }
}

[[nodiscard]] inline std::int32_t saturate_i32(double v) noexcept {
  if (!(v > static_cast<double>(std::numeric_limits<std::int32_t>::min()))) {
    return std::numeric_limits<std::int32_t>::min();
  }
  if (v >= static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
    return std::numeric_limits<std::int32_t>::max();
  }
  return static_cast<std::int32_t>(std::lround(v));
}

}  // namespace kr210::can_backend::emulator_detail
