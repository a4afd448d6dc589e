#pragma once
/// KUKA's axis angles A1..A6 [deg] (what AIPos, ASPos and AK carry and the smartPAD shows) and
/// the model's joints [rad] (config/kr210.yaml): q_deg = sign * A_deg + offset_deg per axis
/// (config/rsi.yaml kuka_axes; the facts behind it in docs/rsi.md). Pure, noexcept, any thread.

#include "kr210/config/rsi.hpp"
#include "kr210/hal/hardware.hpp"
#include "kr210/rsi_backend/protocol.hpp"

namespace kr210::rsi {

[[nodiscard]] hal::JointVector kuka_to_joints(const config::KukaAxisMap& map,
                                              const Axes& a_deg) noexcept;
[[nodiscard]] Axes joints_to_kuka(const config::KukaAxisMap& map,
                                  const hal::JointVector& q_rad) noexcept;
/// A difference of KUKA angles (a correction, a range width) as a joint difference [rad]: the
/// sign only, no offset.
[[nodiscard]] hal::JointVector kuka_delta_to_joints(const config::KukaAxisMap& map,
                                                    const Axes& d_deg) noexcept;

}  // namespace kr210::rsi
