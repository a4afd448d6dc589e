#pragma once
/// kr210::can_backend::Frame: the plain CAN / CAN FD frame every protocol function works on.
///
/// As in lely-core and CANopenNode, the CANopen codec is pure functions over this struct; only the
/// SocketCAN socket class converts it to and from `struct can_frame` / `struct canfd_frame`.
/// Everything here is noexcept, allocation free and safe to call from any thread.
///
/// Stability: this header is shared with the transport code. Add members and flags, never rename
/// or renumber them.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace kr210::can_backend {

inline constexpr std::size_t kClassicMaxLen = 8;
inline constexpr std::size_t kFdMaxLen = 64;
inline constexpr std::uint32_t kStdIdMask = 0x7FFu;       ///< 11-bit identifier
inline constexpr std::uint32_t kExtIdMask = 0x1FFFFFFFu;  ///< 29-bit identifier

/// Bits of Frame::flags.
inline constexpr std::uint8_t kFlagFd = 0x01;   ///< CAN FD frame: len is one of the FD lengths
inline constexpr std::uint8_t kFlagBrs = 0x02;  ///< FD bit-rate switch (data phase at data rate)
inline constexpr std::uint8_t kFlagRtr = 0x04;  ///< remote transmission request (classical only)
inline constexpr std::uint8_t kFlagErr = 0x08;  ///< error frame reported by the controller
inline constexpr std::uint8_t kFlagExt = 0x10;  ///< 29-bit extended identifier
inline constexpr std::uint8_t kFlagEsi = 0x20;  ///< FD error state indicator (sender passive)

struct Frame {
  std::uint32_t id = 0;    ///< identifier (COB-ID), 11 bits unless kFlagExt
  std::uint8_t len = 0;    ///< payload bytes: 0..8 classical, FD lengths up to 64 with kFlagFd
  std::uint8_t flags = 0;  ///< kFlag* bits
  std::array<std::uint8_t, kFdMaxLen> data{};  ///< payload; bytes at and past len are unused
};

[[nodiscard]] constexpr bool is_fd(const Frame& f) noexcept {
  return (f.flags & kFlagFd) != 0;
}
[[nodiscard]] constexpr bool is_rtr(const Frame& f) noexcept {
  return (f.flags & kFlagRtr) != 0;
}
[[nodiscard]] constexpr bool is_error(const Frame& f) noexcept {
  return (f.flags & kFlagErr) != 0;
}
[[nodiscard]] constexpr bool is_extended(const Frame& f) noexcept {
  return (f.flags & kFlagExt) != 0;
}

/// CAN FD data length code (0..15) to payload bytes.
[[nodiscard]] constexpr std::uint8_t dlc_to_len(std::uint8_t dlc) noexcept {
  constexpr std::array<std::uint8_t, 16> table{0, 1,  2,  3,  4,  5,  6,  7,
                                               8, 12, 16, 20, 24, 32, 48, 64};
  return table[dlc & 0x0Fu];
}

/// Smallest DLC whose length holds `len` bytes (FD), 15 for anything above 48.
[[nodiscard]] constexpr std::uint8_t len_to_dlc(std::size_t len) noexcept {
  for (std::uint8_t dlc = 0; dlc < 15; ++dlc) {
    if (dlc_to_len(dlc) >= len) {
      return dlc;
    }
  }
  return 15;
}

/// Smallest valid FD length >= len (what a sender pads to); 64 for anything above 48.
[[nodiscard]] constexpr std::uint8_t fd_padded_len(std::size_t len) noexcept {
  return dlc_to_len(len_to_dlc(len));
}

/// True when `len` is a length a CAN FD frame can carry (0..8, 12, 16, 20, 24, 32, 48, 64).
[[nodiscard]] constexpr bool is_valid_fd_len(std::size_t len) noexcept {
  return len <= kFdMaxLen && fd_padded_len(len) == len;
}

/// True when the frame is well formed: id fits its format, len fits classical or FD, no RTR on
/// FD, BRS/ESI only on FD. Error frames are never "valid" data frames.
[[nodiscard]] constexpr bool is_valid(const Frame& f) noexcept {
  if (is_error(f)) {
    return false;
  }
  const std::uint32_t mask = is_extended(f) ? kExtIdMask : kStdIdMask;
  if ((f.id & ~mask) != 0) {
    return false;
  }
  if (is_fd(f)) {
    return !is_rtr(f) && is_valid_fd_len(f.len);
  }
  if ((f.flags & (kFlagBrs | kFlagEsi)) != 0) {
    return false;
  }
  return f.len <= kClassicMaxLen;
}

// Little-endian byte access through std::memcpy (no aliasing or alignment assumptions).

/// Reads a little-endian integer of type T from `p` (sizeof(T) bytes).
template <typename T>
[[nodiscard]] inline T load_le(const std::uint8_t* p) noexcept {
  static_assert(std::is_integral_v<T>);
  using U = std::make_unsigned_t<T>;
  U value = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    value = static_cast<U>(value | (static_cast<U>(p[i]) << (8 * i)));
  }
  T out;
  std::memcpy(&out, &value, sizeof(T));
  return out;
}

/// Writes `value` little-endian to `p` (sizeof(T) bytes).
template <typename T>
inline void store_le(std::uint8_t* p, T value) noexcept {
  static_assert(std::is_integral_v<T>);
  using U = std::make_unsigned_t<T>;
  U bits;
  std::memcpy(&bits, &value, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    p[i] = static_cast<std::uint8_t>(bits >> (8 * i));
  }
}

/// Reads T at byte `offset` of the payload; false (and `out` untouched) when it would read at or
/// past `len`.
template <typename T>
[[nodiscard]] inline bool get_le(const Frame& f, std::size_t offset, T& out) noexcept {
  if (offset > f.len || sizeof(T) > f.len - offset) {
    return false;
  }
  out = load_le<T>(f.data.data() + offset);
  return true;
}

/// Writes T at byte `offset` of the payload; false when it does not fit in 64 bytes. Does not
/// change len.
template <typename T>
[[nodiscard]] inline bool put_le(Frame& f, std::size_t offset, T value) noexcept {
  if (offset > kFdMaxLen || sizeof(T) > kFdMaxLen - offset) {
    return false;
  }
  store_le<T>(f.data.data() + offset, value);
  return true;
}

/// Payload equality (id, len, flags and the first len bytes).
[[nodiscard]] inline bool operator==(const Frame& a, const Frame& b) noexcept {
  return a.id == b.id && a.len == b.len && a.flags == b.flags &&
         (a.len > kFdMaxLen || std::memcmp(a.data.data(), b.data.data(), a.len) == 0);
}

}  // namespace kr210::can_backend
