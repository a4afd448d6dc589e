// The out-of-line parts of hardware.hpp (the interface every backend implements).
#include "kr210/hal/hardware.hpp"

namespace kr210::hal {

const char* to_string(HoldState s) noexcept {
  switch (s) {
    case HoldState::released:
      return "released";
    case HoldState::engaging:
      return "engaging";
    case HoldState::held:
      return "held";
    case HoldState::releasing:
      return "releasing";
  }
  return "unknown";
}

}  // namespace kr210::hal
