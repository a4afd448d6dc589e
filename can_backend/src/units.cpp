// Joint unit conversion with overflow checks.
#include "kr210/can_backend/units.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace kr210::can_backend {
namespace {

// Rounds and range-checks in double before converting, so an out-of-range value is an error
// instead of the undefined behaviour of a float-to-int cast.
[[nodiscard]] UnitStatus to_int32(double value, std::int32_t& out) noexcept {
  if (!std::isfinite(value)) {
    return UnitStatus::not_finite;
  }
  const double rounded = std::nearbyint(value);
  if (rounded < static_cast<double>(std::numeric_limits<std::int32_t>::min()) ||
      rounded > static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
    return UnitStatus::overflow;
  }
  out = static_cast<std::int32_t>(rounded);
  return UnitStatus::ok;
}

}  // namespace

const char* to_string(UnitStatus s) noexcept {
  switch (s) {
    case UnitStatus::ok:
      return "ok";
    case UnitStatus::overflow:
      return "overflow";
    case UnitStatus::not_finite:
      return "not finite";
  }
  return "?";
}

JointScale make_joint_scale(const config::CanNodeConfig& node) {
  const double per_rad = node.counts_per_motor_turn * node.gear_ratio / (2.0 * std::numbers::pi);
  if (!(per_rad > 0.0) || !std::isfinite(per_rad)) {
    throw std::invalid_argument("joint " + std::to_string(node.joint) +
                                ": counts_per_motor_turn * gear_ratio must be > 0");
  }
  if (node.direction != 1 && node.direction != -1) {
    throw std::invalid_argument("joint " + std::to_string(node.joint) +
                                ": direction must be 1 or -1");
  }
  if (node.zero_offset_counts < std::numeric_limits<std::int32_t>::min() ||
      node.zero_offset_counts > std::numeric_limits<std::int32_t>::max()) {
    throw std::invalid_argument("joint " + std::to_string(node.joint) +
                                ": zero_offset_counts must fit int32");
  }
  return JointScale{per_rad, node.direction, static_cast<std::int32_t>(node.zero_offset_counts)};
}

UnitStatus position_to_counts(const JointScale& s, double position_rad,
                              std::int32_t& counts) noexcept {
  const double raw = s.direction * position_rad * s.counts_per_rad + s.zero_offset_counts;
  return to_int32(raw, counts);
}

double counts_to_position(const JointScale& s, std::int32_t counts) noexcept {
  // int64 difference: counts - offset can exceed int32.
  const auto delta = static_cast<std::int64_t>(counts) - s.zero_offset_counts;
  return s.direction * static_cast<double>(delta) / s.counts_per_rad;
}

UnitStatus velocity_to_counts(const JointScale& s, double velocity_rad_s,
                              std::int32_t& counts_per_s) noexcept {
  return to_int32(s.direction * velocity_rad_s * s.counts_per_rad, counts_per_s);
}

double counts_to_velocity(const JointScale& s, std::int32_t counts_per_s) noexcept {
  return s.direction * static_cast<double>(counts_per_s) / s.counts_per_rad;
}

}  // namespace kr210::can_backend
