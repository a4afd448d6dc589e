#pragma once
/// Several cycle hooks in one slot (Controller::set_cycle_hook takes one): each runs in the order
/// added, on the setpoint the one before left. Once a hook drives the arm (drives_motion()), the
/// hooks after it see ctx.motion = MotionMode::streaming, so a hook that acts only while the
/// controller is idle (a jog) stands aside. The first fault a hook returns wins.
///
/// add() on the set-up thread before the loop starts (allocation free: fixed capacity); update()
/// on the control thread (noexcept, allocation free).

#include "kr210/control/controller.hpp"

#include <array>
#include <stdexcept>

namespace kr210::control {

class CycleHookChain final : public CycleHook {
 public:
  static constexpr int kMaxHooks = 4;

  /// Throws std::length_error beyond kMaxHooks; nullptr is ignored.
  void add(CycleHook* hook) {
    if (hook == nullptr) {
      return;
    }
    if (count_ == kMaxHooks) {
      throw std::length_error("CycleHookChain: more than 4 hooks");
    }
    hooks_[static_cast<std::size_t>(count_++)] = hook;
  }

  HookResult update(const CycleContext& ctx, const hal::JointState& measured,
                    JointState& setpoint) noexcept override {
    HookResult first;
    CycleContext seen = ctx;
    for (int i = 0; i < count_; ++i) {
      CycleHook* hook = hooks_[static_cast<std::size_t>(i)];
      const HookResult r = hook->update(seen, measured, setpoint);
      if (first.fault.ok() && !r.fault.ok()) {
        first = r;
      }
      if (hook->drives_motion() && seen.motion == MotionMode::idle) {
        seen.motion = MotionMode::streaming;
      }
    }
    return first;
  }

  [[nodiscard]] bool drives_motion() const noexcept override {
    for (int i = 0; i < count_; ++i) {
      if (hooks_[static_cast<std::size_t>(i)]->drives_motion()) {
        return true;
      }
    }
    return false;
  }

 private:
  std::array<CycleHook*, kMaxHooks> hooks_{};
  int count_ = 0;
};

}  // namespace kr210::control
