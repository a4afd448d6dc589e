#include "kr210/rsi_backend/axes.hpp"

#include <numbers>

namespace kr210::rsi {
namespace {
constexpr double kDegToRad = std::numbers::pi / 180.0;
}

hal::JointVector kuka_to_joints(const config::KukaAxisMap& map, const Axes& a_deg) noexcept {
  hal::JointVector q;
  for (std::size_t i = 0; i < 6; ++i) {
    q[static_cast<Eigen::Index>(i)] = (map.sign[i] * a_deg[i] + map.offset_deg[i]) * kDegToRad;
  }
  return q;
}

Axes joints_to_kuka(const config::KukaAxisMap& map, const hal::JointVector& q_rad) noexcept {
  Axes a{};
  for (std::size_t i = 0; i < 6; ++i) {
    // sign is +-1, so dividing by it is multiplying by it.
    a[i] = (q_rad[static_cast<Eigen::Index>(i)] / kDegToRad - map.offset_deg[i]) * map.sign[i];
  }
  return a;
}

hal::JointVector kuka_delta_to_joints(const config::KukaAxisMap& map, const Axes& d_deg) noexcept {
  hal::JointVector q;
  for (std::size_t i = 0; i < 6; ++i) {
    q[static_cast<Eigen::Index>(i)] = map.sign[i] * d_deg[i] * kDegToRad;
  }
  return q;
}

}  // namespace kr210::rsi
