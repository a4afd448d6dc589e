// libFuzzer target: the RSI packet parsers (kr210::rsi, rsi_backend/src/protocol.cpp) on
// arbitrary bytes. Nothing may crash or read out of bounds; a packet that parses has finite
// values, and one whose values are of a sane size (|v| < 1e12) writes and parses back to the same
// values (to the 4 decimals the writer keeps).
#include "kr210/rsi_backend/protocol.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace kr = kr210::rsi;

namespace {

void check(bool ok) {
  if (!ok) {
    __builtin_trap();
  }
}

bool sane(const kr::Axes& a) {
  for (const double v : a) {
    check(std::isfinite(v));
    if (std::abs(v) >= 1e12) {
      return false;
    }
  }
  return true;
}

void same(const kr::Axes& a, const kr::Axes& b) {
  for (std::size_t i = 0; i < a.size(); ++i) {
    check(std::abs(a[i] - b[i]) <= 0.6e-4);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::array<char, 8192> buffer{};
  kr::RobPacket rob;
  if (kr::parse_rob(text, rob) == kr::ParseError::none) {
    if (sane(rob.rist) && sane(rob.rsol) && sane(rob.aipos_deg) && sane(rob.aspos_deg)) {
      const std::size_t n = kr::write_rob(buffer, rob);
      check(n > 0);
      kr::RobPacket again;
      check(kr::parse_rob(std::string_view(buffer.data(), n), again) == kr::ParseError::none);
      check(again.ipoc == rob.ipoc && again.delay == rob.delay);
      check(again.has_aipos == rob.has_aipos && again.has_aspos == rob.has_aspos);
      same(again.aipos_deg, rob.aipos_deg);
      same(again.aspos_deg, rob.aspos_deg);
    }
  }
  kr::SenPacket sen;
  if (kr::parse_sen(text, sen) == kr::ParseError::none && sen.type[0] != '\0' && sane(sen.ak_deg)) {
    const std::size_t n = kr::write_sen(buffer, sen.type.data(), sen.ak_deg, sen.ipoc, sen.stop);
    // The writer refuses Type names the parser allows but a SENTYPE cannot be (spaces, ...).
    if (n > 0) {
      kr::SenPacket again;
      check(kr::parse_sen(std::string_view(buffer.data(), n), again) == kr::ParseError::none);
      check(again.ipoc == sen.ipoc && again.stop == sen.stop);
      same(again.ak_deg, sen.ak_deg);
    }
  }
  return 0;
}
