// Bus-load arithmetic for classical CAN and CAN FD.
#include "kr210/can_backend/busload.hpp"

#include "kr210/can_backend/frame.hpp"

#include <stdexcept>

namespace kr210::can_backend {

FdFrameBits fd_frame_bits(std::size_t payload, bool brs, Stuffing stuffing) noexcept {
  const auto n = static_cast<std::uint32_t>(fd_padded_len(payload));
  constexpr std::uint32_t kArbitrationBits = 17;      // SOF, 11-bit id, RRS, IDE, FDF, res, BRS
  constexpr std::uint32_t kTailBits = 1 + 2 + 7 + 3;  // CRC delimiter, ACK slot+delim, EOF, IFS
  const std::uint32_t stuffed_region = kArbitrationBits + 1 + 4 + 8 * n;  // ... ESI, DLC, data
  const bool worst = stuffing == Stuffing::worst_case;
  const std::uint32_t stuff_total = worst ? (stuffed_region - 1) / 4 : 0;
  const std::uint32_t stuff_arbitration = worst ? (kArbitrationBits - 1) / 4 : 0;
  const std::uint32_t crc = n <= 16 ? 17 : 21;
  const std::uint32_t fixed_stuff = n <= 16 ? 6 : 7;  // one per 4 bits of stuff count + CRC
  FdFrameBits bits;
  bits.nominal = kArbitrationBits + stuff_arbitration + kTailBits;
  bits.data = 1 + 4 + 8 * n + (stuff_total - stuff_arbitration) + 4 + crc + fixed_stuff;
  if (!brs) {
    bits.nominal += bits.data;
    bits.data = 0;
  }
  return bits;
}

BusloadResult busload(std::span<const CycleFrame> frames, double rate_hz, BusTiming timing,
                      Stuffing stuffing) {
  if (!(rate_hz > 0.0) || !(timing.nominal_bitrate > 0.0) || timing.data_bitrate < 0.0) {
    throw std::invalid_argument("busload: rate and bit rates must be > 0");
  }
  BusloadResult r;
  for (const CycleFrame& f : frames) {
    const std::size_t limit = timing.fd() ? kFdMaxLen : kClassicMaxLen;
    if (f.payload > limit) {
      throw std::invalid_argument("busload: " + f.name + " has " + std::to_string(f.payload) +
                                  " bytes; a " + (timing.fd() ? "CAN FD" : "classical CAN") +
                                  " frame carries at most " + std::to_string(limit));
    }
    const auto count = static_cast<std::uint64_t>(f.count);
    if (timing.fd()) {
      const FdFrameBits b = fd_frame_bits(f.payload, true, stuffing);
      r.nominal_bits_per_cycle += count * b.nominal;
      r.data_bits_per_cycle += count * b.data;
    } else {
      r.nominal_bits_per_cycle += count * classical_frame_bits(f.payload, stuffing);
    }
    r.frames_per_cycle += f.count;
  }
  r.bits_per_cycle = r.nominal_bits_per_cycle + r.data_bits_per_cycle;
  r.bus_time_per_cycle_s = static_cast<double>(r.nominal_bits_per_cycle) / timing.nominal_bitrate;
  if (timing.fd()) {
    r.bus_time_per_cycle_s += static_cast<double>(r.data_bits_per_cycle) / timing.data_bitrate;
  }
  r.cycle_period_s = 1.0 / rate_hz;
  r.load = r.bus_time_per_cycle_s * rate_hz;
  r.warning = r.load > kBusloadWarning;
  r.fits = r.load <= 1.0;
  return r;
}

std::vector<CycleFrame> cycle_frames(const config::CanConfig& config) {
  const int drives = static_cast<int>(config.nodes.size());
  std::vector<CycleFrame> frames;
  frames.push_back({"SYNC", 0, 1});
  for (const auto& p : config.rpdo) {
    frames.push_back({"RPDO" + std::to_string(p.number), p.byte_length(), drives});
  }
  for (const auto& p : config.tpdo) {
    frames.push_back({"TPDO" + std::to_string(p.number), p.byte_length(), drives});
  }
  return frames;
}

BusTiming bus_timing(const config::CanConfig& config) noexcept {
  BusTiming t;
  t.nominal_bitrate = static_cast<double>(config.bitrate);
  t.data_bitrate = config.fd ? static_cast<double>(config.fd_data_bitrate) : 0.0;
  return t;
}

BusloadResult busload(const config::CanConfig& config) {
  const auto frames = cycle_frames(config);
  return busload(frames, config.rate_hz, bus_timing(config));
}

}  // namespace kr210::can_backend
