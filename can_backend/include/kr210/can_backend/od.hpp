#pragma once
/// kr210::can_backend::od: a tiny CANopen object dictionary, the one a drive emulator serves over
/// SDO: device type, error register, heartbeat, RPDO/TPDO communication and mapping, and the
/// CiA 402 objects (controlword, statusword, modes, position, velocity, target, interpolation
/// period, error code, supported modes).
///
/// Entries are fixed-size values of 1, 2 or 4 bytes. SDO access checks the access type, the data
/// length and the value range and answers with the CiA 301 abort code. Building the dictionary is
/// set-up code (it throws on a bad entry); reads and writes are noexcept and allocation free.

#include "kr210/can_backend/canopen.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace kr210::can_backend::od {

using canopen::SdoAbort;

enum class Access : std::uint8_t {
  ro,      ///< read only (the device may change it)
  wo,      ///< write only
  rw,      ///< read and write
  const_,  ///< read only, never changes
};

struct Entry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t size = 4;  ///< bytes: 1, 2 or 4
  Access access = Access::rw;
  bool is_signed = false;
  bool pdo_mappable = false;
  std::int64_t min = 0;  ///< allowed range of the value (signed or unsigned per is_signed)
  std::int64_t max = 0;
  std::uint32_t value = 0;  ///< raw bits, zero-extended
};

/// Mapping entry value of 0x1600 / 0x1A00 subs: index << 16 | sub << 8 | bits.
[[nodiscard]] constexpr std::uint32_t mapping_value(std::uint16_t index, std::uint8_t sub,
                                                    std::uint8_t bits) noexcept {
  return static_cast<std::uint32_t>(index) << 16 | static_cast<std::uint32_t>(sub) << 8 | bits;
}

/// A VISIBLE_STRING or DOMAIN object (0x1008 device name, vendor strings): up to
/// kMaxStringBytes bytes, moved by segmented SDO when longer than 4.
inline constexpr std::size_t kMaxStringBytes = 128;
struct StringEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  Access access = Access::const_;
  std::size_t length = 0;
  std::array<std::uint8_t, kMaxStringBytes> data{};
  [[nodiscard]] std::string_view view() const noexcept {
    return {reinterpret_cast<const char*>(data.data()), length};
  }
};

class ObjectDictionary {
 public:
  static constexpr std::size_t kCapacity = 192;
  static constexpr std::size_t kStringCapacity = 8;

  ObjectDictionary() = default;
  ObjectDictionary(const ObjectDictionary&) = default;
  ObjectDictionary& operator=(const ObjectDictionary&) = default;

  /// Set-up: adds an entry, kept sorted. Throws std::invalid_argument on a duplicate, a size
  /// other than 1/2/4, min > max, a value outside [min, max], or when full.
  void add(const Entry& entry);

  /// SDO upload: access and existence checks. On SdoAbort::none `value`/`size` are set.
  [[nodiscard]] SdoAbort sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                                  std::uint8_t& size) const noexcept;
  /// SDO download: existence, access, length (`size` must equal the entry's) and range checks.
  [[nodiscard]] SdoAbort sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                   std::uint8_t size) noexcept;

  /// The device's own access, no access check (range is still checked).
  [[nodiscard]] bool set(std::uint16_t index, std::uint8_t sub, std::uint32_t value) noexcept;
  /// The raw value, or `fallback` when the entry does not exist.
  [[nodiscard]] std::uint32_t get(std::uint16_t index, std::uint8_t sub,
                                  std::uint32_t fallback = 0) const noexcept;

  /// Set-up: adds a string object. Throws std::invalid_argument on a duplicate (also of a
  /// numeric entry), a text longer than kMaxStringBytes, or when full.
  void add_string(std::uint16_t index, std::uint8_t sub, Access access, std::string_view text);

  /// SDO upload of any object as bytes (numeric ones little-endian, 1..4 bytes) into `out`
  /// (at least kMaxStringBytes long); `length` is set on SdoAbort::none.
  [[nodiscard]] SdoAbort sdo_read_bytes(std::uint16_t index, std::uint8_t sub,
                                        std::span<std::uint8_t> out,
                                        std::size_t& length) const noexcept;
  /// SDO download of bytes: a numeric entry needs exactly its size (then as sdo_write), a string
  /// takes 0..kMaxStringBytes (more: 0x06070012 length too high).
  [[nodiscard]] SdoAbort sdo_write_bytes(std::uint16_t index, std::uint8_t sub,
                                         std::span<const std::uint8_t> data) noexcept;
  /// The device's own access to a string (no access check); false when absent or too long.
  [[nodiscard]] bool set_string(std::uint16_t index, std::uint8_t sub,
                                std::string_view text) noexcept;

  [[nodiscard]] const StringEntry* find_string(std::uint16_t index,
                                               std::uint8_t sub) const noexcept;
  [[nodiscard]] const Entry* find(std::uint16_t index, std::uint8_t sub) const noexcept;
  [[nodiscard]] bool has_index(std::uint16_t index) const noexcept;
  [[nodiscard]] std::size_t size() const noexcept { return count_; }

 private:
  [[nodiscard]] Entry* find_mut(std::uint16_t index, std::uint8_t sub) noexcept;
  [[nodiscard]] StringEntry* find_string_mut(std::uint16_t index, std::uint8_t sub) noexcept;
  std::array<Entry, kCapacity> entries_{};
  std::size_t count_ = 0;
  std::array<StringEntry, kStringCapacity> strings_{};
  std::size_t string_count_ = 0;
};

/// Objects a CiA 402 drive offers, with their defaults.
struct DriveObjects {
  canopen::NodeId node = 1;
  std::uint32_t device_type = 0x00020192;  ///< CiA 402 servo drive
  std::uint16_t heartbeat_ms = 100;
  std::uint32_t supported_modes = 1u << 7;  ///< 0x6502: bit 7 = cyclic synchronous position
  std::int8_t mode = 8;                     ///< 0x6060 at boot (8 = CSP)
  std::uint8_t interpolation_period_ms = 4;
  /// 0x1018 identity: vendor id, product code, revision number, serial number.
  std::uint32_t vendor_id = 0;
  std::uint32_t product_code = 0;
  std::uint32_t revision = 0;
  std::uint32_t serial = 0;
  std::string_view device_name;       ///< 0x1008 (empty: not present)
  std::string_view hardware_version;  ///< 0x1009 (empty: not present)
  std::string_view software_version;  ///< 0x100A (empty: not present)
};

/// Entries of the pre-defined error field 0x1003 (sub 1 newest .. sub kErrorHistory oldest).
inline constexpr std::uint8_t kErrorHistory = 8;

/// The vendor objects every emulated drive has (manufacturer area 0x2000..), one per access right:
/// 0x2000:00 rw UNSIGNED32 "current limit [mA]" 0..50000 (default 10000), 0x2001:00 ro UNSIGNED16
/// "DC link voltage [0.1 V]" (5600), 0x2002:00 wo UNSIGNED32 "command" (reads abort 0x06010001),
/// 0x2003:00 const UNSIGNED32 "firmware build" (0x20261217), 0x2004:00 rw VISIBLE_STRING
/// "user tag" (empty, up to 128 bytes).
inline constexpr std::uint16_t kVendorCurrentLimit = 0x2000;
inline constexpr std::uint16_t kVendorDcLink = 0x2001;
inline constexpr std::uint16_t kVendorCommand = 0x2002;
inline constexpr std::uint16_t kVendorFirmwareBuild = 0x2003;
inline constexpr std::uint16_t kVendorUserTag = 0x2004;

/// Builds the dictionary of one drive: 0x1000, 0x1001, 0x1003 (error history), 0x1008/0x1009/
/// 0x100A (when given), 0x1018 (identity), the vendor objects above, 0x1017, RPDO 1..4 (0x1400..,
/// 0x1600..), TPDO 1..4 (0x1800.., 0x1A00..; COB-IDs per the predefined connection set, bit 31 set
/// = not valid, mappings empty), 0x603F, 0x6040, 0x6041, 0x6060, 0x6061, 0x6064, 0x606C, 0x607A,
/// 0x60C2, 0x6502. Set-up code.
[[nodiscard]] ObjectDictionary make_drive_dictionary(const DriveObjects& objects);

/// Checks a mapping about to be enabled (sub 0 of 0x1600+n / 0x1A00+n set to `count`): every
/// entry names an existing, PDO-mappable object whose length matches, readable for a TPDO
/// (`transmit`) or writable for an RPDO, and the total fits `max_bits`. Returns the abort code.
[[nodiscard]] SdoAbort check_mapping(const ObjectDictionary& od, std::uint16_t map_index,
                                     std::uint8_t count, bool transmit,
                                     std::size_t max_bits) noexcept;

/// The codec mapping held in 0x1600+n / 0x1A00+n (sub 0 entries).
[[nodiscard]] canopen::PdoMapping read_mapping(const ObjectDictionary& od,
                                               std::uint16_t map_index) noexcept;

}  // namespace kr210::can_backend::od
