#pragma once
/// Bus load of the cyclic drive traffic: frame lengths in bits (classical CAN with worst-case
/// bit stuffing, CAN FD with arbitration at the nominal and data at the data bit rate) and the
/// load of one cycle (SYNC + per-axis RPDOs + TPDOs) at a rate.
///
/// Classical, 11-bit id: bits = 8n + 47 + floor((34 + 8n - 1) / 4), incl. the 3-bit interframe
/// space (Davis et al. 2007): 0 B = 55, 1 B = 65, 6 B = 115, 8 B = 135 bits.
/// CAN FD, 11-bit id, BRS: nominal phase SOF..BRS (17 bits + 4 worst-case stuff bits), CRC
/// delimiter, ACK, EOF, IFS = 34 bits; data phase ESI, DLC, data, the remaining dynamic stuff bits,
/// stuff count (4), CRC-17 (<= 16 B) or CRC-21, and its fixed stuff bits (6 / 7).
///
/// The bit functions are constexpr/noexcept; busload(config) is set-up code (it allocates).

#include "kr210/config/can.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kr210::can_backend {

enum class Stuffing : std::uint8_t { worst_case, none };

/// Bits of one classical data frame with `payload` bytes (0..8), 11-bit id, incl. 3-bit IFS.
[[nodiscard]] constexpr std::uint32_t classical_frame_bits(std::size_t payload,
                                                           Stuffing stuffing) noexcept {
  const auto n = static_cast<std::uint32_t>(payload);
  const std::uint32_t stuff = stuffing == Stuffing::worst_case ? (34 + 8 * n - 1) / 4 : 0;
  return 8 * n + 47 + stuff;
}

/// Bits of one CAN FD frame: those sent at the nominal rate and those at the data rate.
struct FdFrameBits {
  std::uint32_t nominal = 0;
  std::uint32_t data = 0;
};

/// `payload` is padded to the next valid FD length. Without BRS every bit is nominal.
[[nodiscard]] FdFrameBits fd_frame_bits(std::size_t payload, bool brs, Stuffing stuffing) noexcept;

struct BusTiming {
  double nominal_bitrate = 1e6;  ///< [bit/s]
  double data_bitrate = 0.0;     ///< [bit/s]; 0 = classical CAN frames
  [[nodiscard]] bool fd() const noexcept { return data_bitrate > 0.0; }
};

/// Frames of one kind in a cycle.
struct CycleFrame {
  std::string name;         ///< "SYNC", "RPDO1", ...
  std::size_t payload = 0;  ///< bytes before FD padding
  int count = 1;            ///< frames of this kind per cycle
};

struct BusloadResult {
  int frames_per_cycle = 0;
  std::uint64_t bits_per_cycle = 0;  ///< nominal + data bits
  std::uint64_t nominal_bits_per_cycle = 0;
  std::uint64_t data_bits_per_cycle = 0;  ///< 0 for classical CAN
  double bus_time_per_cycle_s = 0.0;
  double cycle_period_s = 0.0;
  double load = 0.0;     ///< bus time / cycle period (1.0 = 100 %)
  bool warning = false;  ///< load > kBusloadWarning
  bool fits = true;      ///< load <= 1.0
};

inline constexpr double kBusloadWarning = 0.70;

/// Load of `frames` every cycle at `rate_hz`. Throws std::invalid_argument on a non-positive
/// rate or bit rate, or a payload too long for the frame kind.
[[nodiscard]] BusloadResult busload(std::span<const CycleFrame> frames, double rate_hz,
                                    BusTiming timing, Stuffing stuffing = Stuffing::worst_case);

/// The cyclic frames of a configuration: SYNC, then per drive every RPDO and TPDO.
[[nodiscard]] std::vector<CycleFrame> cycle_frames(const config::CanConfig& config);

/// The bus timing of a configuration (FD data rate only with fd: true).
[[nodiscard]] BusTiming bus_timing(const config::CanConfig& config) noexcept;

/// The load of a configuration's cycle at its rate and bit rates, worst-case stuffing. The `can`
/// backend's configure refuses a configuration whose result has fits == false.
[[nodiscard]] BusloadResult busload(const config::CanConfig& config);

}  // namespace kr210::can_backend
