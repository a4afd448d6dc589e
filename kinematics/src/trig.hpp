#pragma once
// Private to kr210::kinematics: sine and cosine that are exact at the DH table's right angles,
// and the one place the modified-DH transform is written.

#include "kr210/kinematics/model.hpp"

#include <Eigen/Core>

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

/// t = t * Rx(alpha) * Tx(a) * Rz(theta) * Tz(d), the modified-DH step, with the sine and cosine
/// of theta (= q + theta_offset) given. Written as column operations on t: a rotation about x or
/// z mixes two columns, a translation along an axis adds that column. Factors that are the
/// identity in the row (alpha = 0, a = 0, d = 0) are skipped; exact 0 and +-1 keep zeros exact.
inline void apply_dh(Pose& t, const DhRow& row, SinCos theta) noexcept {
  auto m = t.matrix().topRows<3>();
  if (row.alpha_rad != 0.0) {
    const auto [sa, ca] = sincos_exact(row.alpha_rad);
    const Eigen::Vector3d y = m.col(1);
    m.col(1) = ca * y + sa * m.col(2);
    m.col(2) = ca * m.col(2) - sa * y;
  }
  if (row.a_m != 0.0) {
    m.col(3) += row.a_m * m.col(0);
  }
  const Eigen::Vector3d x = m.col(0);
  m.col(0) = theta.c * x + theta.s * m.col(1);
  m.col(1) = theta.c * m.col(1) - theta.s * x;
  if (row.d_m != 0.0) {
    m.col(3) += row.d_m * m.col(2);
  }
}

/// apply_dh for joint value q [rad].
inline void apply_dh(Pose& t, const DhRow& row, double q_rad) noexcept {
  apply_dh(t, row, sincos_exact(q_rad + row.theta_offset_rad));
}

}  // namespace kr210::kinematics::detail
