#pragma once
/// The phase ids (kr210::motion::Phase, a telemetry contract) under kr210::control.

#include "kr210/motion/phase.hpp"

namespace kr210::control {

using motion::kPhaseCount;
using motion::Phase;
using motion::phase_name;

}  // namespace kr210::control
