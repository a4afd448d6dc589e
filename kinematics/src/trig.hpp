#pragma once
// Private to kr210::kinematics: sine and cosine that are exact at the DH table's right angles.

#include "kr210/kinematics/model.hpp"

#include <cmath>

namespace kr210::kinematics::detail {

struct SinCos {
  double s;
  double c;
};

/// sin and cos of `x` [rad]. 0, +-pi/2 and +-pi give exact 0 and +-1 (std::cos(pi/2) is 6e-17),
/// so the zeros of the DH table stay zeros and FK does not pay for trig on the fixed angles.
[[nodiscard]] inline SinCos sincos_exact(double x) noexcept {
  constexpr double kHalfPi = kPi / 2.0;
  if (x == 0.0) {
    return {0.0, 1.0};
  }
  if (x == kHalfPi) {
    return {1.0, 0.0};
  }
  if (x == -kHalfPi) {
    return {-1.0, 0.0};
  }
  if (x == kPi || x == -kPi) {
    return {0.0, -1.0};
  }
  return {std::sin(x), std::cos(x)};
}

}  // namespace kr210::kinematics::detail
