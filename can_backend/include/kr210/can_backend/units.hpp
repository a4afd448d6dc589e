#pragma once
/// Unit conversion per joint: drive counts (int32, objects 0x6064 / 0x607A / 0x606C) to joint
/// radians and back, from the node's encoder resolution, gear ratio, direction and zero offset.
///
///   angle [rad] = direction * 2 pi * (counts - zero_offset) / (counts_per_motor_turn * gear_ratio)
///
/// Conversions are noexcept and allocation free (cycle-safe, any thread). A position or velocity
/// that does not fit int32 is reported as UnitStatus::overflow, never wrapped.

#include "kr210/config/can.hpp"

#include <cstdint>

namespace kr210::can_backend {

enum class UnitStatus : std::uint8_t { ok, overflow, not_finite };

[[nodiscard]] const char* to_string(UnitStatus s) noexcept;

struct JointScale {
  double counts_per_rad = 1.0;  ///< > 0: counts_per_motor_turn * gear_ratio / (2 pi)
  int direction = 1;            ///< +1 or -1
  std::int32_t zero_offset_counts = 0;
};

/// From a node of can.yaml (set-up code; throws std::invalid_argument on a zero scale).
[[nodiscard]] JointScale make_joint_scale(const config::CanNodeConfig& node);

/// Position [rad] to counts, rounded to nearest.
[[nodiscard]] UnitStatus position_to_counts(const JointScale& s, double position_rad,
                                            std::int32_t& counts) noexcept;
/// Counts to position [rad].
[[nodiscard]] double counts_to_position(const JointScale& s, std::int32_t counts) noexcept;
/// Velocity [rad/s] to counts/s (no offset), rounded to nearest.
[[nodiscard]] UnitStatus velocity_to_counts(const JointScale& s, double velocity_rad_s,
                                            std::int32_t& counts_per_s) noexcept;
/// Counts/s to velocity [rad/s].
[[nodiscard]] double counts_to_velocity(const JointScale& s, std::int32_t counts_per_s) noexcept;

}  // namespace kr210::can_backend
