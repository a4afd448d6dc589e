#pragma once
/// The real-time plane's datagrams, layout version 1: pure encode/decode over byte buffers
/// (sans-I/O, no socket here; any thread, noexcept, allocation free).
///
/// All fields little-endian, fixed size, no padding. f64 is IEEE 754 binary64.
///
/// Target, peer -> controller (kTargetSize = 80 bytes), one per peer cycle:
///   off size  field
///     0  4    magic   u32 0x5452324B (bytes "K2RT")
///     4  2    version u16 = 1
///     6  2    size    u16 = 80 (the whole datagram; any other length is dropped)
///     8  1    type    u8: 1 joint target, 2 Cartesian target, 3 state query (values ignored
///                     but finite: only asks for a state reply, never starts or feeds a stream;
///                     a client reads the current pose with it before it starts streaming)
///     9  1    flags   u8: bit 0 `final` (the last target: the arm comes to rest there and the
///                     stream ends without a fault); bits 1..7 must be 0
///    10  2    reserved, must be 0
///    12  4    sequence u32, +1 per target (wraps); an older or repeated one is `late`, dropped
///    16  8    sender time u64 [ns], the peer's monotonic clock (0: unknown, the loop's time of
///             arrival is used); velocity feed-forward is estimated from it
///    24 48    value f64[6]: joint q1..q6 [rad], or gripper_link in base_link as
///             x, y, z [m], roll, pitch, yaw [rad] (URDF fixed axes, R = Rz(y) Ry(p) Rx(r))
///    72  4    reserved, must be 0
///    76  4    crc32 u32 (IEEE 802.3: reflected 0xEDB88320, init and final xor 0xFFFFFFFF)
///             over bytes 0..75
///
/// State, controller -> peer (kStateSize = 240 bytes), one reply per accepted target or query:
///     0  4    magic, 4 2 version = 1, 6 2 size = 240
///     8  1    type = 0x81
///     9  1    plane u8: 0 waiting (no stream), 1 streaming, 2 released (stopped: pause the
///             stream for timeout_cycles to start a new one), 3 fault (acknowledge on the control
///             plane, then pause and restart)
///    10  1    safety u8 (control::SafetyState: 0 ok, 1 stopping, 2 fault)
///    11  1    fault u8 (control::FaultReason; 0 none, stream_timeout ...)
///    12  4    sequence u32 of the last target the loop took
///    16  8    cycle u64 of the loop
///    24  8    t_s f64, the loop time [s]
///    32 48    q f64[6] measured [rad]
///    80 48    qd f64[6] measured [rad/s]
///   128 48    q_cmd f64[6] commanded [rad]
///   176 24    tcp xyz f64[3] of the measured q [m]
///   200 24    tcp rpy f64[3] [rad]
///   224  4    received u32 (accepted targets), 228 4 dropped u32, 232 4 late u32
///   236  4    crc32 over bytes 0..235
///
/// A later version changes `version`; a decoder of version 1 drops every other version.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace kr210::streaming {

inline constexpr std::uint32_t kMagic = 0x5452324Bu;  // "K2RT" in memory order
inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::size_t kTargetSize = 80;
inline constexpr std::size_t kStateSize = 240;

enum class TargetType : std::uint8_t { joint = 1, cartesian = 2, query = 3 };
inline constexpr std::uint8_t kStateType = 0x81;
inline constexpr std::uint8_t kFlagFinal = 0x01;

/// A decoded target.
struct Target {
  TargetType type = TargetType::joint;
  bool final_target = false;
  std::uint32_t sequence = 0;
  std::uint64_t sender_time_ns = 0;
  std::array<double, 6> value{};  ///< joints [rad] or x, y, z [m], roll, pitch, yaw [rad]
};

enum class PlaneMode : std::uint8_t { waiting = 0, streaming = 1, released = 2, fault = 3 };
[[nodiscard]] const char* to_string(PlaneMode mode) noexcept;

/// A decoded state reply.
struct StateReply {
  PlaneMode plane = PlaneMode::waiting;
  std::uint8_t safety = 0;
  std::uint8_t fault = 0;
  std::uint32_t sequence = 0;
  std::uint64_t cycle = 0;
  double t_s = 0.0;
  std::array<double, 6> q{};
  std::array<double, 6> qd{};
  std::array<double, 6> q_cmd{};
  std::array<double, 3> tcp_xyz{};
  std::array<double, 3> tcp_rpy{};
  std::uint32_t received = 0;
  std::uint32_t dropped = 0;
  std::uint32_t late = 0;
};

/// Why a datagram was refused, in the order the checks run.
enum class DecodeStatus : std::uint8_t {
  ok,
  wrong_size,  ///< length differs from the fixed size (shorter, or oversized)
  bad_magic,
  bad_version,
  bad_size_field,
  bad_crc,
  bad_type,
  bad_flags,   ///< unknown flag bits or a non-zero reserved field
  not_finite,  ///< a value is NaN or infinite
};
[[nodiscard]] const char* to_string(DecodeStatus status) noexcept;

/// CRC-32 (IEEE 802.3) of `bytes`; crc32("123456789") = 0xCBF43926.
[[nodiscard]] std::uint32_t crc32(std::span<const std::uint8_t> bytes) noexcept;

void encode_target(const Target& target, std::span<std::uint8_t, kTargetSize> out) noexcept;
/// Checks everything above; `out` is written only on ok.
[[nodiscard]] DecodeStatus decode_target(std::span<const std::uint8_t> bytes, Target& out) noexcept;

void encode_state(const StateReply& state, std::span<std::uint8_t, kStateSize> out) noexcept;
[[nodiscard]] DecodeStatus decode_state(std::span<const std::uint8_t> bytes,
                                        StateReply& out) noexcept;

}  // namespace kr210::streaming
