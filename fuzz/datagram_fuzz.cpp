// libFuzzer target: the real-time plane's datagram decoders (kr210::streaming, datagram.cpp) on
// arbitrary bytes. A datagram that decodes must encode to the very same bytes (the layout has no
// slack: every reserved byte is checked), and decoded values are finite.
#include "kr210/streaming/datagram.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace ks = kr210::streaming;

namespace {

void check(bool ok) {
  if (!ok) {
    __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  ks::Target target;
  if (ks::decode_target(bytes, target) == ks::DecodeStatus::ok) {
    check(size == ks::kTargetSize);
    for (const double v : target.value) {
      check(std::isfinite(v));
    }
    std::array<std::uint8_t, ks::kTargetSize> again{};
    ks::encode_target(target, again);
    check(std::memcmp(again.data(), data, ks::kTargetSize) == 0);
  }
  ks::StateReply state;
  if (ks::decode_state(bytes, state) == ks::DecodeStatus::ok) {
    check(size == ks::kStateSize);
    std::array<std::uint8_t, ks::kStateSize> again{};
    ks::encode_state(state, again);
    check(std::memcmp(again.data(), data, ks::kStateSize) == 0);
  }
  // The same bytes resealed with a correct CRC reach the field checks behind it.
  if (size == ks::kTargetSize || size == ks::kStateSize) {
    std::array<std::uint8_t, ks::kStateSize> sealed{};
    std::memcpy(sealed.data(), data, size);
    const std::uint32_t crc = ks::crc32(std::span<const std::uint8_t>(sealed.data(), size - 4));
    for (int i = 0; i < 4; ++i) {
      sealed[size - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (8 * i));
    }
    const std::span<const std::uint8_t> resealed(sealed.data(), size);
    if (ks::decode_target(resealed, target) == ks::DecodeStatus::ok) {
      std::array<std::uint8_t, ks::kTargetSize> again{};
      ks::encode_target(target, again);
      check(std::memcmp(again.data(), sealed.data(), ks::kTargetSize) == 0);
    }
    if (ks::decode_state(resealed, state) == ks::DecodeStatus::ok) {
      std::array<std::uint8_t, ks::kStateSize> again{};
      ks::encode_state(state, again);
      check(std::memcmp(again.data(), sealed.data(), ks::kStateSize) == 0);
    }
  }
  return 0;
}
