#pragma once
/// kr210::can_backend::names: the one table of CANopen error names, used by every message, log
/// and --json that shows an EMCY error code (CiA 301 / CiA 402, also in 0x603F and 0x1003) or an
/// SDO abort code (CiA 301). Each name goes beside its raw code, never instead of it.
///
///   emcy_name(0x2310)              -> "continuous over-current"
///   emcy_name(0x2399)              -> "current, device output side" (its class: no exact entry)
///   describe_emcy(0x3210)          -> "0x3210 (DC link over-voltage)"
///   sdo_abort_name(0x06010002)     -> "attempt to write a read-only object"
///   describe_sdo_abort(0x06010002) -> "0x06010002 (attempt to write a read-only object)"
///
/// The *_name functions are noexcept, allocation free and return static strings (real-time safe);
/// the describe_* ones allocate (set-up and command-line code).

#include <cstdint>
#include <span>
#include <string>

namespace kr210::can_backend::names {

struct EmcyName {
  std::uint16_t code = 0;
  const char* name = "";
};
struct SdoAbortName {
  std::uint32_t code = 0;
  const char* name = "";
};

/// The name of an EMCY error code: its own entry, else its class (the code with its low 4, then
/// 8, then 12 bits cleared: 0x2399 -> "current, device output side"), 0xFF00..0xFFFF "device
/// specific". Never null; "unknown error code" when not even the class is defined.
[[nodiscard]] const char* emcy_name(std::uint16_t code) noexcept;
/// True when `code` has an entry of its own (not only a class name).
[[nodiscard]] bool emcy_code_known(std::uint16_t code) noexcept;
/// "0x2310 (continuous over-current)".
[[nodiscard]] std::string describe_emcy(std::uint16_t code);

/// The name of an SDO abort code, "unknown abort code" for one CiA 301 does not define.
[[nodiscard]] const char* sdo_abort_name(std::uint32_t code) noexcept;
[[nodiscard]] bool sdo_abort_known(std::uint32_t code) noexcept;
/// "0x06010002 (attempt to write a read-only object)".
[[nodiscard]] std::string describe_sdo_abort(std::uint32_t code);

/// Names of the bits set in an error register 0x1001 ("generic", "current", "voltage",
/// "temperature", "communication", "device profile", "reserved", "manufacturer"), by bit 0..7.
[[nodiscard]] const char* error_register_bit_name(int bit) noexcept;

/// The whole tables, sorted by code (for tests and documentation).
[[nodiscard]] std::span<const EmcyName> emcy_table() noexcept;
[[nodiscard]] std::span<const SdoAbortName> sdo_abort_table() noexcept;

}  // namespace kr210::can_backend::names
