#pragma once
/// The RSI backend's configuration (config/rsi.yaml): where the PC listens for the KR C4, the
/// SENTYPE of its replies, the RSI cycle, the reference of the correction AK, the AXISCORR window
/// mirrored from the RSI context, what a missed cycle does, when silence is a fault, and the
/// mapping between KUKA's axis angles A1..A6 and the model's joints (docs/rsi.md).
/// Loading is set-up code: it allocates and throws ConfigError naming file, key and line.

#include <array>
#include <cstdint>
#include <string>

namespace kr210::config {

enum class RsiReference : std::uint8_t { aspos, aipos };
enum class RsiMissedCycle : std::uint8_t {
  count,  ///< count every late or missed reply, keep going (the KRC's Timeout ends RSI)
  fault,  ///< also latch a fault after max_missed_consecutive missed cycles in a row
};

/// q_joint_deg = sign * A_kuka_deg + offset_deg, per axis (and back: A = (q - offset) * sign).
struct KukaAxisMap {
  std::array<double, 6> sign{-1, 1, 1, -1, 1, -1};
  std::array<double, 6> offset_deg{0, 90, -90, 0, 0, 0};
};

struct RsiConfig {
  std::string listen_address = "0.0.0.0";        ///< IPv4 address to bind (the RSI interface's)
  int listen_port = 49152;                       ///< the ethernet XML's <PORT>
  std::string sentype = "KR210CTL";              ///< the ethernet XML's <SENTYPE>
  int cycle_ms = 4;                              ///< 4 (#IPO_FAST) or 12 (#IPO)
  RsiReference reference = RsiReference::aspos;  ///< AK = command - first ASPos (or AIPos)
  /// The RSI context's AXISCORR window [deg], relative to the start position; a correction
  /// outside it is refused before it is sent. Default: KUKA's axis ranges seen from HOME.
  std::array<double, 6> axiscorr_lower_deg{-185, -50, -210, -350, -125, -350};
  std::array<double, 6> axiscorr_upper_deg{185, 85, 65, 350, 125, 350};
  RsiMissedCycle missed_cycle = RsiMissedCycle::count;
  int max_missed_consecutive = 10;       ///< policy fault: this many missed cycles in a row latch
  double silence_timeout_s = 0.03;       ///< no <Rob> for this long latches rsi_silent
  double first_packet_timeout_s = 10.0;  ///< activate waits this long for the KRC's first packet
  KukaAxisMap axes;
};

[[nodiscard]] RsiConfig load_rsi_config(const std::string& path);
[[nodiscard]] RsiConfig parse_rsi_config(const std::string& text, const std::string& name);
/// default_config_dir() + "/rsi.yaml".
[[nodiscard]] std::string default_rsi_config_path();

}  // namespace kr210::config
