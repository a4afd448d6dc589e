#pragma once
// The bus the vcan tests of tests/can_backend use: KR210_VCAN, or vcan0 (tools/vcan-tests sets
// up vcan0 in the guest, or natively where the kernel has vcan).
#include <cstdlib>
#include <string>

namespace kr210::can_backend::test {

inline std::string vcan_name() {
  const char* env = std::getenv("KR210_VCAN");
  return env != nullptr && *env != '\0' ? env : "vcan0";
}

}  // namespace kr210::can_backend::test
