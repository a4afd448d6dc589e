#pragma once
/// Phase ids of motion steps, as recorded in telemetry (column `phase`) and shown by the viewer.
/// The numbers are a file-format contract: append new phases, never renumber.

#include <cstdint>

namespace kr210::motion {

enum class Phase : std::uint8_t {
  idle = 0,
  to_pregrasp = 1,
  approach = 2,
  grasp = 3,
  lift = 4,
  to_bin = 5,
  release = 6,
  retreat = 7,
  home = 8,
  done = 9,
  failed = 10,
  stopping = 11,
  user_motion = 12,
};

inline constexpr int kPhaseCount = 13;

/// Lower-case name of a phase ("to_pregrasp"); "unknown" outside the enum.
constexpr const char* phase_name(Phase phase) noexcept {
  constexpr const char* names[kPhaseCount] = {
      "idle",    "to_pregrasp", "approach", "grasp",  "lift",     "to_bin",     "release",
      "retreat", "home",        "done",     "failed", "stopping", "user_motion"};
  const auto index = static_cast<int>(phase);
  return index < kPhaseCount ? names[index] : "unknown";
}

}  // namespace kr210::motion
