#pragma once
/// The RSI packets (KUKA RobotSensorInterface over Ethernet), sans I/O: pure functions over text.
///
/// Robot to PC, every RSI cycle (4 ms with #IPO_FAST, 12 ms with #IPO):
///   <Rob TYPE="KUKA"><RIst X=".." Y=".." Z=".." A=".." B=".." C=".."/><RSol .../>
///   <AIPos A1=".." .. A6=".."/><ASPos .../><Delay D="n"/><IPOC>n</IPOC></Rob>
/// PC to robot, once per received packet:
///   <Sen Type="SENTYPE"><AK A1=".." .. A6=".."/><IPOC>n</IPOC>[<Stop>1</Stop>]</Sen>
///
/// The parsers are bounded (kMaxPacketBytes, kMaxElements), validating (every number finite and
/// complete, every known element at most once, the root closed) and allocation free: they may
/// run on the control thread. A packet they refuse leaves `out` unspecified and names why.
/// Elements the parser does not know (extra signals wired in the RSI context, EIPos, ...) are
/// skipped, as long as they are well formed. Any thread; no state.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace kr210::rsi {

inline constexpr std::size_t kMaxPacketBytes = 4096;  ///< longer packets are refused
inline constexpr int kMaxElements = 64;               ///< child elements of the root
inline constexpr std::size_t kMaxSenTypeBytes = 32;   ///< SENTYPE names are short
using Axes = std::array<double, 6>;                   ///< A1..A6 [deg] (or X Y Z A B C)

/// What one <Rob> packet carried; a has_* flag says whether the element came.
struct RobPacket {
  bool has_rist = false, has_rsol = false, has_aipos = false, has_aspos = false;
  bool has_delay = false;
  Axes rist{};              ///< Cartesian actual: X Y Z [mm], A B C [deg]
  Axes rsol{};              ///< Cartesian setpoint
  Axes aipos_deg{};         ///< axis actual A1..A6 [deg]
  Axes aspos_deg{};         ///< axis setpoint A1..A6 [deg]
  std::uint64_t delay = 0;  ///< the KRC's count of late packets (Delay D)
  std::uint64_t ipoc = 0;   ///< cycle stamp, to be echoed
};

/// What one <Sen> packet carried (the KRC side, for the emulator and tests).
struct SenPacket {
  std::array<char, kMaxSenTypeBytes + 1> type{};  ///< the Type attribute, NUL-terminated
  bool has_ak = false;
  Axes ak_deg{};
  std::uint64_t ipoc = 0;
  bool stop = false;  ///< <Stop>1</Stop>
};

enum class ParseError : std::uint8_t {
  none,
  empty,
  too_long,           ///< over kMaxPacketBytes
  bad_root,           ///< not <Rob ...> (or <Sen ...>), or not closed
  bad_syntax,         ///< a tag, attribute or text that is not well formed
  too_many,           ///< over kMaxElements children
  duplicate,          ///< a known element twice
  bad_number,         ///< an attribute or text that is not one finite number
  missing_attribute,  ///< a known element without one of its attributes
  missing_ipoc,
  trailing_data,  ///< something after the root's end tag
};
[[nodiscard]] const char* to_string(ParseError e) noexcept;

[[nodiscard]] ParseError parse_rob(std::string_view text, RobPacket& out) noexcept;
[[nodiscard]] ParseError parse_sen(std::string_view text, SenPacket& out) noexcept;

/// Writes a <Sen> reply into `out` (no terminating NUL) and returns its length; 0 when it does
/// not fit, a value is not finite or `type` is longer than kMaxSenTypeBytes. AK with 4 decimals
/// (0.1 mdeg), as the KRC reads DOUBLE elements.
[[nodiscard]] std::size_t write_sen(std::span<char> out, std::string_view type, const Axes& ak_deg,
                                    std::uint64_t ipoc, bool stop) noexcept;

/// Writes a <Rob TYPE="KUKA"> packet with the elements whose has_* flag is set (the emulator).
[[nodiscard]] std::size_t write_rob(std::span<char> out, const RobPacket& packet) noexcept;

}  // namespace kr210::rsi
