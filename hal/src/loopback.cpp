#include "kr210/hal/loopback.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <ctime>
#include <limits>

namespace kr210::hal {

namespace {
std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace

LoopbackHardware::LoopbackHardware(const JointVector& initial_position_rad)
    : initial_position_rad_(initial_position_rad) {
  for (auto& offset : offset_rad_) {
    offset.store(0.0);
  }
  state_.position_rad = initial_position_rad_;
}

Status LoopbackHardware::configure() {
  if (!initial_position_rad_.allFinite()) {
    return Status::failure("loopback: initial position is not finite");
  }
  state_ = JointState{};
  state_.position_rad = initial_position_rad_;
  state_.drive.fill(DriveStatus::disabled);
  latched_.position_rad = initial_position_rad_;
  latched_.velocity_ff_rad_s.setZero();
  gripper_state_ = {gripper_open_m_.load(), 0.0, true, false};
  latched_gripper_ = GripperCommand{};
  gripper_busy_cycles_ = 0;
  hold_state_ = HoldState::released;
  hold_wanted_ = false;
  hold_cycles_ = 0;
  configured_ = true;
  spdlog::info("loopback: configured (ideal machine, state follows command)");
  return Status::success();
}

Status LoopbackHardware::activate() {
  if (!configured_) {
    return Status::failure("loopback: activate called before configure");
  }
  // Nothing jumps: the first command is the measured position.
  command_.position_rad = state_.position_rad;
  command_.velocity_ff_rad_s.setZero();
  latched_ = command_;
  state_.drive.fill(DriveStatus::enabled);
  active_.store(true);
  spdlog::info("loopback: active");
  return Status::success();
}

Status LoopbackHardware::deactivate() {
  state_.drive.fill(DriveStatus::disabled);
  active_.store(false);
  spdlog::info("loopback: deactivated");
  return Status::success();
}

Status LoopbackHardware::shutdown() {
  active_.store(false);
  configured_ = false;
  return Status::success();
}

ReturnType LoopbackHardware::read(Duration time, Duration /*period*/) noexcept {
  reads_.fetch_add(1, std::memory_order_relaxed);
  if (const auto delay = delay_ns_.load(std::memory_order_relaxed); delay > 0) {
    const auto until = monotonic_ns() + delay;
    while (monotonic_ns() < until) {
    }
  }
  if (const char* reason = read_error_.load(std::memory_order_relaxed); reason != nullptr) {
    set_error("%s", reason);
    return ReturnType::error;
  }
  if (hold_state_ == HoldState::released) {
    state_.position_rad = latched_.position_rad;
    state_.velocity_rad_s = latched_.velocity_ff_rad_s;
  } else {
    // The brakes hold (or the drives hold while they close and open): nothing moves.
    state_.position_rad = held_position_rad_;
    state_.velocity_rad_s.setZero();
  }
  if (hold_supported_) {
    state_.drive.fill(hold_state_ == HoldState::held ? DriveStatus::disabled
                                                     : DriveStatus::enabled);
  }
  for (int j = 0; j < kNumJoints; ++j) {
    state_.position_rad[j] +=
        offset_rad_[static_cast<std::size_t>(j)].load(std::memory_order_relaxed);
  }
  if (const int joint = nan_joint_.load(std::memory_order_relaxed);
      joint >= 0 && joint < kNumJoints) {
    state_.position_rad[joint] = std::numeric_limits<double>::quiet_NaN();
  }
  if (!freeze_stamp_.load(std::memory_order_relaxed)) {
    state_.stamp = time;
  }
  // The gripper accepts a new open/close with one cycle of "not done", then has finished: the
  // runner sees busy -> done as from a real gripper. Closing holds an object unless told not to.
  if (gripper_busy_cycles_ > 0) {
    --gripper_busy_cycles_;
    gripper_state_.done = false;
  } else if (latched_gripper_.action == GripperAction::open) {
    gripper_state_ = {gripper_open_m_.load(std::memory_order_relaxed), 0.0, true, false};
  } else if (latched_gripper_.action == GripperAction::close) {
    const bool holds = holds_on_close_.load(std::memory_order_relaxed);
    gripper_state_ = {gripper_closed_m_.load(std::memory_order_relaxed),
                      holds ? latched_gripper_.max_force_n : 0.0, true, holds};
  }
  clear_error();
  return ReturnType::ok;
}

ReturnType LoopbackHardware::write(Duration /*time*/, Duration /*period*/) noexcept {
  writes_.fetch_add(1, std::memory_order_relaxed);
  if (const char* reason = write_error_.load(std::memory_order_relaxed); reason != nullptr) {
    set_error("%s", reason);
    return ReturnType::error;
  }
  if (hold_state_ != HoldState::released) {
    if ((command_.position_rad - held_position_rad_).cwiseAbs().maxCoeff() > 1e-9) {
      moves_against_brake_.fetch_add(1, std::memory_order_relaxed);
    }
    ++hold_cycles_;
    if (hold_state_ == HoldState::engaging && hold_cycles_ >= engage_cycles_) {
      hold_state_ = HoldState::held;
    } else if (hold_state_ == HoldState::releasing && hold_cycles_ >= release_cycles_) {
      hold_state_ = HoldState::released;
      releases_.fetch_add(1, std::memory_order_relaxed);
      latched_.position_rad = held_position_rad_;  // the next read measures where it was held
      latched_.velocity_ff_rad_s.setZero();
    }
  } else {
    latched_ = command_;
  }
  const GripperAction action = gripper_command_.action;
  if (action != GripperAction::hold && action != latched_gripper_.action) {
    gripper_busy_cycles_ = 1;
  }
  if (action != GripperAction::hold) {
    latched_gripper_ = gripper_command_;
  }
  return ReturnType::ok;
}

void LoopbackHardware::set_position_offset(int joint, double offset_rad) noexcept {
  if (joint >= 0 && joint < kNumJoints) {
    offset_rad_[static_cast<std::size_t>(joint)].store(offset_rad);
  }
}

void LoopbackHardware::enable_hold(int engage_cycles, int release_cycles,
                                   double hold_after_s) noexcept {
  hold_supported_ = true;
  engage_cycles_ = engage_cycles;
  release_cycles_ = release_cycles;
  hold_after_s_ = hold_after_s;
}

bool LoopbackHardware::request_hold(bool hold) noexcept {
  if (!hold_supported_ || !active_.load(std::memory_order_relaxed)) {
    return false;
  }
  if (hold == hold_wanted_) {
    return true;
  }
  hold_wanted_ = hold;
  hold_cycles_ = 0;
  if (hold) {
    if (hold_state_ == HoldState::released) {
      held_position_rad_ = latched_.position_rad;
    }
    holds_.fetch_add(1, std::memory_order_relaxed);
    hold_state_ = HoldState::engaging;
  } else {
    hold_state_ = HoldState::releasing;
  }
  return true;
}

void LoopbackHardware::set_gripper_range(double open_m, double closed_m) noexcept {
  gripper_open_m_.store(open_m);
  gripper_closed_m_.store(closed_m);
}

}  // namespace kr210::hal
