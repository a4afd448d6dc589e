// A tiny object dictionary with CiA 301 SDO access checks.
#include "kr210/can_backend/od.hpp"

#include "kr210/can_backend/cia402.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

namespace kr210::can_backend::od {
namespace {

[[nodiscard]] bool key_less(const Entry& e, std::uint16_t index, std::uint8_t sub) noexcept {
  return e.index < index || (e.index == index && e.sub < sub);
}

[[nodiscard]] std::int64_t interpret(const Entry& e, std::uint32_t raw) noexcept {
  if (e.is_signed) {
    return canopen::sign_extend(raw, 8u * e.size);
  }
  return static_cast<std::int64_t>(raw);
}

[[nodiscard]] std::uint32_t size_mask(std::uint8_t size) noexcept {
  return size >= 4 ? 0xFFFFFFFFu : (1u << (8 * size)) - 1u;
}

std::string hex(std::uint16_t index, std::uint8_t sub) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04X:%02X", index, sub);
  return buf;
}

}  // namespace

void ObjectDictionary::add(const Entry& entry) {
  if (entry.size != 1 && entry.size != 2 && entry.size != 4) {
    throw std::invalid_argument("object " + hex(entry.index, entry.sub) +
                                ": size must be 1, 2 or 4");
  }
  if (entry.min > entry.max || interpret(entry, entry.value) < entry.min ||
      interpret(entry, entry.value) > entry.max) {
    throw std::invalid_argument("object " + hex(entry.index, entry.sub) +
                                ": default outside its range");
  }
  if (count_ >= kCapacity) {
    throw std::invalid_argument("object dictionary full");
  }
  auto* begin = entries_.data();
  auto* end = begin + count_;
  auto* pos = std::lower_bound(begin, end, entry, [](const Entry& a, const Entry& b) {
    return key_less(a, b.index, b.sub);
  });
  if (pos != end && pos->index == entry.index && pos->sub == entry.sub) {
    throw std::invalid_argument("object " + hex(entry.index, entry.sub) + " added twice");
  }
  std::move_backward(pos, end, end + 1);
  *pos = entry;
  ++count_;
}

const Entry* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) const noexcept {
  const auto* begin = entries_.data();
  const auto* end = begin + count_;
  const auto* pos = std::lower_bound(
      begin, end, 0, [index, sub](const Entry& e, int) { return key_less(e, index, sub); });
  if (pos != end && pos->index == index && pos->sub == sub) {
    return pos;
  }
  return nullptr;
}

Entry* ObjectDictionary::find_mut(std::uint16_t index, std::uint8_t sub) noexcept {
  return const_cast<Entry*>(static_cast<const ObjectDictionary*>(this)->find(index, sub));
}

bool ObjectDictionary::has_index(std::uint16_t index) const noexcept {
  const auto* begin = entries_.data();
  const auto* end = begin + count_;
  const auto* pos =
      std::lower_bound(begin, end, 0, [index](const Entry& e, int) { return e.index < index; });
  if (pos != end && pos->index == index) {
    return true;
  }
  for (std::size_t i = 0; i < string_count_; ++i) {
    if (strings_[i].index == index) {
      return true;
    }
  }
  return false;
}

void ObjectDictionary::add_string(std::uint16_t index, std::uint8_t sub, Access access,
                                  std::string_view text) {
  if (text.size() > kMaxStringBytes) {
    throw std::invalid_argument("object " + hex(index, sub) + ": the text has " +
                                std::to_string(text.size()) + " bytes, at most " +
                                std::to_string(kMaxStringBytes) + " fit");
  }
  if (find(index, sub) != nullptr || find_string(index, sub) != nullptr) {
    throw std::invalid_argument("object " + hex(index, sub) + " added twice");
  }
  if (string_count_ >= kStringCapacity) {
    throw std::invalid_argument("object dictionary: no room for string " + hex(index, sub));
  }
  StringEntry& e = strings_[string_count_++];
  e.index = index;
  e.sub = sub;
  e.access = access;
  e.length = text.size();
  std::copy(text.begin(), text.end(), e.data.begin());
}

const StringEntry* ObjectDictionary::find_string(std::uint16_t index,
                                                 std::uint8_t sub) const noexcept {
  for (std::size_t i = 0; i < string_count_; ++i) {
    if (strings_[i].index == index && strings_[i].sub == sub) {
      return &strings_[i];
    }
  }
  return nullptr;
}

StringEntry* ObjectDictionary::find_string_mut(std::uint16_t index, std::uint8_t sub) noexcept {
  return const_cast<StringEntry*>(
      static_cast<const ObjectDictionary*>(this)->find_string(index, sub));
}

SdoAbort ObjectDictionary::sdo_read_bytes(std::uint16_t index, std::uint8_t sub,
                                          std::span<std::uint8_t> out,
                                          std::size_t& length) const noexcept {
  if (const StringEntry* s = find_string(index, sub)) {
    if (s->access == Access::wo) {
      return SdoAbort::write_only;
    }
    if (out.size() < s->length) {
      return SdoAbort::out_of_memory;
    }
    std::copy_n(s->data.begin(), s->length, out.begin());
    length = s->length;
    return SdoAbort::none;
  }
  std::uint32_t value = 0;
  std::uint8_t size = 0;
  const SdoAbort a = sdo_read(index, sub, value, size);
  if (a != SdoAbort::none) {
    return a;
  }
  if (out.size() < size) {
    return SdoAbort::out_of_memory;
  }
  for (std::uint8_t i = 0; i < size; ++i) {
    out[i] = static_cast<std::uint8_t>(value >> (8 * i));
  }
  length = size;
  return SdoAbort::none;
}

SdoAbort ObjectDictionary::sdo_write_bytes(std::uint16_t index, std::uint8_t sub,
                                           std::span<const std::uint8_t> data) noexcept {
  if (StringEntry* s = find_string_mut(index, sub)) {
    if (s->access == Access::ro || s->access == Access::const_) {
      return SdoAbort::read_only;
    }
    if (data.size() > kMaxStringBytes) {
      return SdoAbort::length_too_high;
    }
    std::copy(data.begin(), data.end(), s->data.begin());
    s->length = data.size();
    return SdoAbort::none;
  }
  const Entry* e = find(index, sub);
  if (e != nullptr && data.size() != e->size) {
    if (e->access == Access::ro || e->access == Access::const_) {
      return SdoAbort::read_only;
    }
    return data.size() > e->size ? SdoAbort::length_too_high : SdoAbort::length_too_low;
  }
  std::uint32_t value = 0;
  for (std::size_t i = 0; i < data.size() && i < 4; ++i) {
    value |= static_cast<std::uint32_t>(data[i]) << (8 * i);
  }
  return sdo_write(index, sub, value, static_cast<std::uint8_t>(data.size() > 4 ? 0 : data.size()));
}

bool ObjectDictionary::set_string(std::uint16_t index, std::uint8_t sub,
                                  std::string_view text) noexcept {
  StringEntry* s = find_string_mut(index, sub);
  if (s == nullptr || text.size() > kMaxStringBytes) {
    return false;
  }
  std::copy(text.begin(), text.end(), s->data.begin());
  s->length = text.size();
  return true;
}

SdoAbort ObjectDictionary::sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                                    std::uint8_t& size) const noexcept {
  const Entry* e = find(index, sub);
  if (e == nullptr) {
    return has_index(index) ? SdoAbort::no_subindex : SdoAbort::no_object;
  }
  if (e->access == Access::wo) {
    return SdoAbort::write_only;
  }
  value = e->value;
  size = e->size;
  return SdoAbort::none;
}

SdoAbort ObjectDictionary::sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                     std::uint8_t size) noexcept {
  Entry* e = find_mut(index, sub);
  if (e == nullptr) {
    return has_index(index) ? SdoAbort::no_subindex : SdoAbort::no_object;
  }
  if (e->access == Access::ro || e->access == Access::const_) {
    return SdoAbort::read_only;
  }
  if (size != e->size) {
    return SdoAbort::length_mismatch;
  }
  const std::uint32_t raw = value & size_mask(size);
  const std::int64_t v = interpret(*e, raw);
  if (v < e->min || v > e->max) {
    return SdoAbort::value_range;
  }
  e->value = raw;
  return SdoAbort::none;
}

bool ObjectDictionary::set(std::uint16_t index, std::uint8_t sub, std::uint32_t value) noexcept {
  Entry* e = find_mut(index, sub);
  if (e == nullptr) {
    return false;
  }
  const std::uint32_t raw = value & size_mask(e->size);
  const std::int64_t v = interpret(*e, raw);
  if (v < e->min || v > e->max) {
    return false;
  }
  e->value = raw;
  return true;
}

std::uint32_t ObjectDictionary::get(std::uint16_t index, std::uint8_t sub,
                                    std::uint32_t fallback) const noexcept {
  const Entry* e = find(index, sub);
  return e != nullptr ? e->value : fallback;
}

ObjectDictionary make_drive_dictionary(const DriveObjects& o) {
  constexpr std::int64_t kU8 = 0xFF;
  constexpr std::int64_t kU16 = 0xFFFF;
  constexpr std::int64_t kU32 = 0xFFFFFFFF;
  constexpr std::int64_t kI32Min = std::numeric_limits<std::int32_t>::min();
  constexpr std::int64_t kI32Max = std::numeric_limits<std::int32_t>::max();
  ObjectDictionary od;
  auto u = [&od](std::uint16_t index, std::uint8_t sub, std::uint8_t size, Access access,
                 std::int64_t max, std::uint32_t value, bool mappable = false) {
    od.add(Entry{index, sub, size, access, false, mappable, 0, max, value});
  };
  auto s = [&od](std::uint16_t index, std::uint8_t sub, std::uint8_t size, Access access,
                 std::int64_t min, std::int64_t max, std::uint32_t value, bool mappable) {
    od.add(Entry{index, sub, size, access, true, mappable, min, max, value});
  };
  u(0x1000, 0, 4, Access::const_, kU32, o.device_type);
  u(0x1001, 0, 1, Access::ro, kU8, 0, true);
  // Pre-defined error field: sub 0 the number of entries (write 0 to clear), 1 newest.
  u(0x1003, 0, 1, Access::rw, kErrorHistory, 0);
  for (std::uint8_t sub = 1; sub <= kErrorHistory; ++sub) {
    u(0x1003, sub, 4, Access::ro, kU32, 0);
  }
  if (!o.device_name.empty()) {
    od.add_string(0x1008, 0, Access::const_, o.device_name);
  }
  if (!o.hardware_version.empty()) {
    od.add_string(0x1009, 0, Access::const_, o.hardware_version);
  }
  if (!o.software_version.empty()) {
    od.add_string(0x100A, 0, Access::const_, o.software_version);
  }
  u(0x1018, 0, 1, Access::const_, kU8, 4);
  u(0x1018, 1, 4, Access::const_, kU32, o.vendor_id);
  u(0x1018, 2, 4, Access::const_, kU32, o.product_code);
  u(0x1018, 3, 4, Access::const_, kU32, o.revision);
  u(0x1018, 4, 4, Access::const_, kU32, o.serial);
  u(kVendorCurrentLimit, 0, 4, Access::rw, 50000, 10000);
  u(kVendorDcLink, 0, 2, Access::ro, kU16, 5600, true);
  u(kVendorCommand, 0, 4, Access::wo, kU32, 0);
  u(kVendorFirmwareBuild, 0, 4, Access::const_, kU32, 0x20261217);
  od.add_string(kVendorUserTag, 0, Access::rw, "");
  u(0x1017, 0, 2, Access::rw, kU16, o.heartbeat_ms);
  // Heartbeat consumer: one entry, (node id << 16) | time in ms; 0 = off (the master sets it).
  u(0x1016, 0, 1, Access::const_, kU8, 1);
  u(0x1016, 1, 4, Access::rw, kU32, 0);
  for (std::uint16_t n = 0; n < 4; ++n) {
    const auto pdo = static_cast<int>(n + 1);
    // Communication: sub 1 COB-ID (bit 31 = not valid), sub 2 transmission type.
    u(static_cast<std::uint16_t>(0x1400 + n), 0, 1, Access::const_, kU8, 2);
    u(static_cast<std::uint16_t>(0x1400 + n), 1, 4, Access::rw, kU32,
      0x80000000u | canopen::cob_rpdo(pdo, o.node));
    u(static_cast<std::uint16_t>(0x1400 + n), 2, 1, Access::rw, kU8, 1);
    u(static_cast<std::uint16_t>(0x1800 + n), 0, 1, Access::const_, kU8, 2);
    u(static_cast<std::uint16_t>(0x1800 + n), 1, 4, Access::rw, kU32,
      0x80000000u | canopen::cob_tpdo(pdo, o.node));
    u(static_cast<std::uint16_t>(0x1800 + n), 2, 1, Access::rw, kU8, 1);
    // Mapping: sub 0 count 0..8, subs 1..8 index << 16 | sub << 8 | bits.
    for (const std::uint16_t base : {std::uint16_t{0x1600}, std::uint16_t{0x1A00}}) {
      const auto index = static_cast<std::uint16_t>(base + n);
      u(index, 0, 1, Access::rw, 8, 0);
      for (std::uint8_t sub = 1; sub <= 8; ++sub) {
        u(index, sub, 4, Access::rw, kU32, 0);
      }
    }
  }
  u(cia402::kObjErrorCode, 0, 2, Access::ro, kU16, 0, true);
  u(cia402::kObjControlword, 0, 2, Access::rw, kU16, 0, true);
  u(cia402::kObjStatusword, 0, 2, Access::ro, kU16, 0, true);
  s(cia402::kObjModesOfOperation, 0, 1, Access::rw, -128, 127, static_cast<std::uint8_t>(o.mode),
    true);
  s(cia402::kObjModesDisplay, 0, 1, Access::ro, -128, 127, static_cast<std::uint8_t>(o.mode), true);
  s(cia402::kObjPositionActual, 0, 4, Access::ro, kI32Min, kI32Max, 0, true);
  s(cia402::kObjVelocityActual, 0, 4, Access::ro, kI32Min, kI32Max, 0, true);
  s(cia402::kObjTargetPosition, 0, 4, Access::rw, kI32Min, kI32Max, 0, true);
  u(cia402::kObjInterpolationPeriod, 0, 1, Access::const_, kU8, 2);
  u(cia402::kObjInterpolationPeriod, 1, 1, Access::rw, kU8, o.interpolation_period_ms);
  s(cia402::kObjInterpolationPeriod, 2, 1, Access::rw, -128, 63, static_cast<std::uint8_t>(-3),
    false);
  u(cia402::kObjSupportedModes, 0, 4, Access::const_, kU32, o.supported_modes);
  // Abort connection option (0 none, 1 fault, 2 disable voltage, 3 quick stop): 0 until the master
  // configures it, so a drive nobody set up does not watch anybody. Quick stop option: 2 (CiA
  // default: quick-stop ramp, then Switch on disabled); 3/4 (torque ramps) are not emulated.
  s(cia402::kObjAbortConnectionOption, 0, 2, Access::rw, 0, 3, 0, false);
  s(cia402::kObjQuickStopOption, 0, 2, Access::rw, 0, 6, 2, false);
  return od;
}

SdoAbort check_mapping(const ObjectDictionary& od, std::uint16_t map_index, std::uint8_t count,
                       bool transmit, std::size_t max_bits) noexcept {
  if (count > 8) {
    return SdoAbort::value_range;
  }
  std::size_t bits = 0;
  for (std::uint8_t sub = 1; sub <= count; ++sub) {
    const std::uint32_t m = od.get(map_index, sub);
    const auto index = static_cast<std::uint16_t>(m >> 16);
    const auto object_sub = static_cast<std::uint8_t>(m >> 8);
    const auto length = static_cast<std::uint8_t>(m);
    const Entry* e = od.find(index, object_sub);
    if (e == nullptr || !e->pdo_mappable || length != 8u * e->size) {
      return SdoAbort::cannot_map;
    }
    const bool readable = e->access != Access::wo;
    const bool writable = e->access == Access::rw || e->access == Access::wo;
    if (transmit ? !readable : !writable) {
      return SdoAbort::cannot_map;
    }
    bits += length;
  }
  return bits <= max_bits ? SdoAbort::none : SdoAbort::pdo_too_long;
}

canopen::PdoMapping read_mapping(const ObjectDictionary& od, std::uint16_t map_index) noexcept {
  canopen::PdoMapping mapping;
  const auto count = static_cast<std::uint8_t>(od.get(map_index, 0));
  for (std::uint8_t sub = 1; sub <= count && sub <= 8; ++sub) {
    const std::uint32_t m = od.get(map_index, sub);
    (void)mapping.add(static_cast<std::uint16_t>(m >> 16), static_cast<std::uint8_t>(m >> 8),
                      static_cast<std::uint8_t>(m));
  }
  return mapping;
}

}  // namespace kr210::can_backend::od
