// CanHardware brakes: the master-managed brake output (0x60FE sub 1) of every RPDO, and the hold
// on the brakes that the controller asks for after standing still (hold_with_brake). Control
// thread (noexcept, allocation free) except engage_brakes_before_disable (set-up thread).
#include "can_internal.hpp"

#include <algorithm>
#include <cmath>

namespace kr210::can_backend {

namespace {
using detail::Clock;
using namespace detail;  // NOLINT: the helpers of can_internal.hpp

[[nodiscard]] bool enables(std::uint16_t controlword) noexcept {
  // Enable operation (0x000F) in the bits of the command; bit 4 and up (homing start, halt) may
  // ride along.
  return (controlword & 0x008Fu) == cia402::cw::kEnableOperation;
}
}  // namespace

std::uint32_t CanHardware::brake_outputs(const Node& node,
                                         std::uint16_t controlword) const noexcept {
  const auto j = static_cast<std::size_t>(node.joint);
  if (config_.nodes[j].brake.mode != config::CanBrakeMode::master) {
    return 0;
  }
  // Released only while the master enables a drive that is enabled and wants it released: any
  // other command (quick stop, disable, shutdown) and any other state engage it.
  const bool release = brakes_released_ && enables(controlword) &&
                       node.stats.state == cia402::State::operation_enabled;
  return release ? 0u : kBrakeEngage;
}

bool CanHardware::supports_hold() const noexcept {
  return std::any_of(config_.nodes.begin(), config_.nodes.end(),
                     [](const auto& n) { return n.brake.mode != config::CanBrakeMode::none; });
}

double CanHardware::hold_after_s() const noexcept {
  return config_.hold_with_brake ? config_.hold_after_s : 0.0;
}

int CanHardware::brake_delay_ms(bool release, bool master_only) const noexcept {
  int ms = 0;
  for (const config::CanNodeConfig& n : config_.nodes) {
    if (n.brake.mode == config::CanBrakeMode::master ||
        (!master_only && n.brake.mode == config::CanBrakeMode::drive)) {
      ms = std::max(ms, release ? n.brake.release_ms : n.brake.engage_ms);
    }
  }
  // Plus two bus cycles: an output (or a controlword) takes effect at the SYNC after the one it
  // was sent before, so the drive's own delay starts up to that much later than the master's.
  const int cycle_ms = static_cast<int>(std::ceil(1000.0 / config_.rate_hz));
  return ms > 0 ? ms + 2 * cycle_ms : 0;
}

bool CanHardware::request_hold(bool hold) noexcept {
  if (!active_ || !supports_hold() || fault_ != CanFault::none) {
    return false;
  }
  if (hold == hold_wanted_) {
    return true;
  }
  hold_wanted_ = hold;
  const hal::Duration now = steady_now();
  for (Node& node : nodes_) {
    node.machine.request(cia402::Target::enabled, now);
    if (!hold) {
      // On the way back, where the drive is (a disabled drive has no target of its own).
      node.hold_target_counts = node.stats.position_counts;
    } else if (hold_state_ == hal::HoldState::released) {
      // Hold where the drive was last told to be (the command at rest); a hold asked again
      // while releasing keeps the target it had.
      node.hold_target_counts = node.stats.target_counts;
    }
  }
  if (hold) {
    // The master-managed brakes close while every drive still holds position.
    brakes_released_ = false;
    hold_state_ = hal::HoldState::engaging;
    hold_phase_ = HoldPhase::closing;
    hold_phase_until_ = now + std::chrono::milliseconds(brake_delay_ms(false, true));
  } else {
    hold_state_ = hal::HoldState::releasing;
    hold_phase_ = HoldPhase::enabling;
  }
  return true;
}

bool CanHardware::hold_allows(cia402::State s) const noexcept {
  // While holding a drive is on its way between Operation enabled and Switched on.
  return hold_state_ != hal::HoldState::released &&
         (s == cia402::State::operation_enabled || s == cia402::State::switched_on ||
          s == cia402::State::ready_to_switch_on);
}

void CanHardware::step_hold(hal::Duration now) noexcept {
  if (hold_phase_ == HoldPhase::none) {
    return;
  }
  int reached = 0;
  for (Node& node : nodes_) {
    const cia402::DriveStateMachine::Step step = node.machine.update(node.stats.statusword, now);
    if (step.progress == cia402::Progress::reached) {
      ++reached;
    } else if (step.progress == cia402::Progress::timed_out ||
               step.progress == cia402::Progress::fault) {
      latch(CanFault::drive_disabled, node.joint,
            "node %d (joint A%d): did not reach %s while %s the brakes (stayed in %s, statusword "
            "0x%04X)",
            int{node.id}, node.joint + 1, cia402::to_string(node.machine.target()),
            hold_wanted_ ? "holding on" : "releasing", cia402::to_string(step.state),
            unsigned{node.stats.statusword});
      return;
    }
  }
  const bool all = reached == hal::kNumJoints;
  switch (hold_phase_) {
    case HoldPhase::closing:
      if (now >= hold_phase_until_) {
        for (Node& node : nodes_) {
          node.machine.request(cia402::Target::switched_on, now);
        }
        hold_phase_ = HoldPhase::disabling;
      }
      break;
    case HoldPhase::disabling:
      if (all) {
        // Drive-managed brakes close on the disable, each after its own engage_ms.
        hold_phase_until_ = now + std::chrono::milliseconds(brake_delay_ms(false, false));
        hold_phase_ = HoldPhase::settling;
      }
      break;
    case HoldPhase::settling:
      if (now >= hold_phase_until_) {
        hold_phase_ = HoldPhase::held;
        hold_state_ = hal::HoldState::held;
      }
      break;
    case HoldPhase::held:
      break;
    case HoldPhase::enabling:
      if (all) {
        brakes_released_ = true;
        hold_phase_until_ = now + std::chrono::milliseconds(brake_delay_ms(true, false));
        hold_phase_ = HoldPhase::opening;
      }
      break;
    case HoldPhase::opening:
      if (now >= hold_phase_until_) {
        hold_phase_ = HoldPhase::none;
        hold_state_ = hal::HoldState::released;
        // The command starts where the brakes held the arm.
        for (const Node& node : nodes_) {
          command_.position_rad[node.joint] =
              counts_to_position(node.scale, node.stats.position_counts);
          command_.velocity_ff_rad_s[node.joint] = 0.0;
        }
      }
      break;
    case HoldPhase::none:
      break;
  }
}

}  // namespace kr210::can_backend
