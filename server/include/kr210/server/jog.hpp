#pragma once
/// Jogging on the control thread: a control::CycleHook that, while the controller is idle and
/// safety ok, drives the setpoint itself at a commanded joint velocity (per axis) or TCP twist
/// (base or tool frame, through the damped least-squares inverse of the Jacobian), ramped within
/// an acceleration bound, braking before every joint limit. A dead-man: the command lapses when
/// it is not renewed within `deadman_s` of loop time, and the jog then ramps down to rest. When a
/// fault latches (or any motion starts) it lets go at once and the controller's own stop takes
/// over from the last command; a new jog command is needed afterwards.
///
/// Threads: command() from one thread at a time (the server serialises its callers), on_cycle*
/// on the control thread (noexcept, allocation free), active() from any thread.

#include "kr210/control/controller.hpp"
#include "kr210/control/spsc_ring.hpp"
#include "kr210/kinematics/model.hpp"

#include <array>
#include <atomic>

namespace kr210::server {

struct JogLimits {
  double joint_velocity_fraction = 0.25;     ///< 100 % = this fraction of each joint's limit
  double joint_acceleration_fraction = 0.5;  ///< ramp = this fraction of each joint's limit
  double linear_m_s = 0.25;                  ///< 100 % Cartesian linear speed [m/s]
  double angular_rad_s = 0.5;                ///< 100 % Cartesian angular speed [rad/s]
  double deadman_s = 0.2;                    ///< renew within this [s] or the jog stops
  double limit_margin_rad = 0.02;            ///< braking ends this far inside each limit
};

/// What the server sends: zero velocities (or kind stop) stop the jog.
struct JogCommand {
  enum class Kind : std::uint8_t { stop, joint, cartesian };
  Kind kind = Kind::stop;
  int axis = 0;
  double fraction = 0.0;  ///< joint: -1..1 of the jog velocity limit
  bool tool_frame = false;
  std::array<double, 6> twist_fraction{};  ///< linear xyz, angular xyz: -1..1 each (plain array:
                                           ///< the ring needs nothrow copies)
};

class JogHook final : public control::CycleHook {
 public:
  JogHook(const kinematics::RobotModel& model, const JogLimits& limits, double period_s);
  JogHook(const JogHook&) = delete;
  JogHook& operator=(const JogHook&) = delete;

  /// Queues a command (it renews the dead-man). False if the ring is full.
  bool command(const JogCommand& command) noexcept;
  /// True while the jog drives the setpoint (commanded or still ramping down).
  [[nodiscard]] bool active() const noexcept { return active_.load(std::memory_order_acquire); }
  /// Test only (serve --debug-api): the next idle cycle writes a command one velocity limit
  /// beyond joint 1's, so the controller's own supervisor latches command_velocity_limit.
  void inject_fault() noexcept { inject_.store(true, std::memory_order_release); }
  /// Another hook to run after this one (e.g. the real-time plane), or nullptr.
  void set_next(control::CycleHook* next) noexcept { next_ = next; }
  /// Forget everything (set-up thread, before a new Controller starts).
  void reset() noexcept;

  void on_cycle_state(control::MotionMode motion, control::SafetyState safety) noexcept override;
  void on_cycle(double t_s, const hal::JointState& measured,
                control::JointState& setpoint) noexcept override;
  /// While the jog drives the setpoint (or ramps down): the controller then reports
  /// MotionMode::streaming, is not at rest, and its stop (request_stop, shutdown, a fault) brakes
  /// from the jog's last command on the jerk-limited stop before anything is disabled.
  [[nodiscard]] bool drives_motion() const noexcept override {
    return driving_ || (next_ != nullptr && next_->drives_motion());
  }

 private:
  const kinematics::RobotModel& model_;
  JogLimits limits_;
  double period_s_;
  kinematics::JointVector vmax_;
  kinematics::JointVector amax_;
  control::SpscRing<JogCommand> ring_;
  control::CycleHook* next_ = nullptr;
  std::atomic<bool> active_{false};
  std::atomic<bool> inject_{false};
  std::atomic<bool> reset_{false};

  // Control thread.
  bool may_drive_ = false;
  std::uint64_t cycles_ = 0;  ///< cycles since reset()
  bool driving_ = false;
  JogCommand current_{};
  double renewed_s_ = -1.0;
  kinematics::JointVector q_ = kinematics::JointVector::Zero();
  kinematics::JointVector qd_ = kinematics::JointVector::Zero();
};

}  // namespace kr210::server
