#include "kr210/streaming/datagram.hpp"

#include <cmath>
#include <cstring>

namespace kr210::streaming {
namespace {

// Little-endian field access, independent of the host's byte order.
void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) {
    p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}
void put_u64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) {
    p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}
void put_f64(std::uint8_t* p, double v) noexcept {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  put_u64(p, bits);
}
std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) {
    v = (v << 8) | p[i];
  }
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) {
    v = (v << 8) | p[i];
  }
  return v;
}
double get_f64(const std::uint8_t* p) noexcept {
  const std::uint64_t bits = get_u64(p);
  double v = 0.0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

constexpr std::array<std::uint32_t, 256> make_crc_table() noexcept {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) {
      c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    table[i] = c;
  }
  return table;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

void put_header(std::uint8_t* p, std::size_t size, std::uint8_t type) noexcept {
  put_u32(p, kMagic);
  put_u16(p + 4, kVersion);
  put_u16(p + 6, static_cast<std::uint16_t>(size));
  p[8] = type;
}

// The checks every datagram shares: length, magic, version, size field, CRC.
DecodeStatus check_frame(std::span<const std::uint8_t> bytes, std::size_t size) noexcept {
  if (bytes.size() != size) {
    return DecodeStatus::wrong_size;
  }
  const std::uint8_t* p = bytes.data();
  if (get_u32(p) != kMagic) {
    return DecodeStatus::bad_magic;
  }
  if (get_u16(p + 4) != kVersion) {
    return DecodeStatus::bad_version;
  }
  if (get_u16(p + 6) != size) {
    return DecodeStatus::bad_size_field;
  }
  if (get_u32(p + size - 4) != crc32(bytes.first(size - 4))) {
    return DecodeStatus::bad_crc;
  }
  return DecodeStatus::ok;
}

void put_f64s(std::uint8_t* p, const double* v, int n) noexcept {
  for (int i = 0; i < n; ++i) {
    put_f64(p + 8 * i, v[i]);
  }
}
bool get_f64s(const std::uint8_t* p, double* v, int n) noexcept {
  bool finite = true;
  for (int i = 0; i < n; ++i) {
    v[i] = get_f64(p + 8 * i);
    finite = finite && std::isfinite(v[i]);
  }
  return finite;
}

}  // namespace

const char* to_string(PlaneMode mode) noexcept {
  switch (mode) {
    case PlaneMode::waiting:
      return "waiting";
    case PlaneMode::streaming:
      return "streaming";
    case PlaneMode::released:
      return "released";
    case PlaneMode::fault:
      return "fault";
  }
  return "unknown";
}

const char* to_string(DecodeStatus status) noexcept {
  switch (status) {
    case DecodeStatus::ok:
      return "ok";
    case DecodeStatus::wrong_size:
      return "wrong_size";
    case DecodeStatus::bad_magic:
      return "bad_magic";
    case DecodeStatus::bad_version:
      return "bad_version";
    case DecodeStatus::bad_size_field:
      return "bad_size_field";
    case DecodeStatus::bad_crc:
      return "bad_crc";
    case DecodeStatus::bad_type:
      return "bad_type";
    case DecodeStatus::bad_flags:
      return "bad_flags";
    case DecodeStatus::not_finite:
      return "not_finite";
  }
  return "unknown";
}

std::uint32_t crc32(std::span<const std::uint8_t> bytes) noexcept {
  std::uint32_t c = 0xFFFFFFFFu;
  for (const std::uint8_t b : bytes) {
    c = kCrcTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  }
  return c ^ 0xFFFFFFFFu;
}

void encode_target(const Target& t, std::span<std::uint8_t, kTargetSize> out) noexcept {
  std::uint8_t* p = out.data();
  std::memset(p, 0, kTargetSize);
  put_header(p, kTargetSize, static_cast<std::uint8_t>(t.type));
  p[9] = t.final_target ? kFlagFinal : 0;
  put_u32(p + 12, t.sequence);
  put_u64(p + 16, t.sender_time_ns);
  put_f64s(p + 24, t.value.data(), 6);
  put_u32(p + 76, crc32(std::span<const std::uint8_t>(p, 76)));
}

DecodeStatus decode_target(std::span<const std::uint8_t> bytes, Target& out) noexcept {
  if (const DecodeStatus s = check_frame(bytes, kTargetSize); s != DecodeStatus::ok) {
    return s;
  }
  const std::uint8_t* p = bytes.data();
  if (p[8] < static_cast<std::uint8_t>(TargetType::joint) ||
      p[8] > static_cast<std::uint8_t>(TargetType::query)) {
    return DecodeStatus::bad_type;
  }
  if ((p[9] & ~kFlagFinal) != 0 || get_u16(p + 10) != 0 || get_u32(p + 72) != 0) {
    return DecodeStatus::bad_flags;
  }
  Target t;
  t.type = static_cast<TargetType>(p[8]);
  t.final_target = (p[9] & kFlagFinal) != 0;
  t.sequence = get_u32(p + 12);
  t.sender_time_ns = get_u64(p + 16);
  if (!get_f64s(p + 24, t.value.data(), 6)) {
    return DecodeStatus::not_finite;
  }
  out = t;
  return DecodeStatus::ok;
}

void encode_state(const StateReply& s, std::span<std::uint8_t, kStateSize> out) noexcept {
  std::uint8_t* p = out.data();
  std::memset(p, 0, kStateSize);
  put_header(p, kStateSize, kStateType);
  p[9] = static_cast<std::uint8_t>(s.plane);
  p[10] = s.safety;
  p[11] = s.fault;
  put_u32(p + 12, s.sequence);
  put_u64(p + 16, s.cycle);
  put_f64(p + 24, s.t_s);
  put_f64s(p + 32, s.q.data(), 6);
  put_f64s(p + 80, s.qd.data(), 6);
  put_f64s(p + 128, s.q_cmd.data(), 6);
  put_f64s(p + 176, s.tcp_xyz.data(), 3);
  put_f64s(p + 200, s.tcp_rpy.data(), 3);
  put_u32(p + 224, s.received);
  put_u32(p + 228, s.dropped);
  put_u32(p + 232, s.late);
  put_u32(p + 236, crc32(std::span<const std::uint8_t>(p, 236)));
}

DecodeStatus decode_state(std::span<const std::uint8_t> bytes, StateReply& out) noexcept {
  if (const DecodeStatus s = check_frame(bytes, kStateSize); s != DecodeStatus::ok) {
    return s;
  }
  const std::uint8_t* p = bytes.data();
  if (p[8] != kStateType) {
    return DecodeStatus::bad_type;
  }
  if (p[9] > static_cast<std::uint8_t>(PlaneMode::fault)) {
    return DecodeStatus::bad_flags;
  }
  StateReply s;
  s.plane = static_cast<PlaneMode>(p[9]);
  s.safety = p[10];
  s.fault = p[11];
  s.sequence = get_u32(p + 12);
  s.cycle = get_u64(p + 16);
  s.t_s = get_f64(p + 24);
  bool finite = std::isfinite(s.t_s);
  finite = get_f64s(p + 32, s.q.data(), 6) && finite;
  finite = get_f64s(p + 80, s.qd.data(), 6) && finite;
  finite = get_f64s(p + 128, s.q_cmd.data(), 6) && finite;
  finite = get_f64s(p + 176, s.tcp_xyz.data(), 3) && finite;
  finite = get_f64s(p + 200, s.tcp_rpy.data(), 3) && finite;
  if (!finite) {
    return DecodeStatus::not_finite;
  }
  s.received = get_u32(p + 224);
  s.dropped = get_u32(p + 228);
  s.late = get_u32(p + 232);
  out = s;
  return DecodeStatus::ok;
}

}  // namespace kr210::streaming
