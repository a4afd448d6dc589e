#pragma once
/// Jogging on the control thread: a control::CycleHook that, while the controller is idle and
/// safety ok, drives the setpoint itself at a commanded joint velocity (per axis) or TCP twist
/// (base or tool frame, through the damped least-squares inverse of the Jacobian), ramped within
/// an acceleration bound, braking before every joint limit. A dead-man: the command lapses when
/// it is not renewed within `deadman_s` of loop time, and the jog then ramps down to rest. When a
/// fault latches (or any motion starts) it lets go at once and the controller's own stop takes
/// over from the last command; a new jog command is needed afterwards.
///
/// With a guard (set_guard, the scene), every cycle of a commanded jog checks where the arm would
/// come to rest if it went on at the commanded velocity for kLookaheadCycles more and then braked:
/// the middle and the end of that braking path must be clear of the scene; where they are not the
/// jog is braked now, stops short of the contact and counts a stop (stops(): the part and the
/// object) instead of a fault. Joint limits are braked for in the same way.
///
/// Threads: command() from one thread at a time (the server serialises its callers), on_cycle*
/// on the control thread (noexcept, allocation free), active() and stops() from any thread.

#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/scene_check.hpp"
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

/// The jog's predictive check (control thread: noexcept, allocation free): is q clear? When not,
/// `part` and `obstacle` name the pair (static names).
class JogGuard {
 public:
  virtual ~JogGuard() = default;
  [[nodiscard]] virtual bool clear(const kinematics::JointVector& q, const char*& part,
                                   const char*& obstacle) noexcept = 0;
};

/// The guard of the scene: control::SceneCheck at a clearance and gripper opening that other
/// threads may change at any time (atomics). The check's workspace is the control thread's.
class SceneJogGuard final : public JogGuard {
 public:
  /// Clearance from the scene's task.clearance, gripper open. Allocates (set-up).
  SceneJogGuard(const config::RobotConfig& robot, const config::SceneConfig& scene);
  bool clear(const kinematics::JointVector& q, const char*& part,
             const char*& obstacle) noexcept override;
  /// The clearance a jog must keep [m] (any thread).
  void set_clearance(double clearance_m) noexcept {
    clearance_m_.store(clearance_m, std::memory_order_relaxed);
  }
  [[nodiscard]] double scene_clearance_m() const noexcept { return check_.clearance_m(); }
  /// The gripper's inner gap [m] (any thread).
  void set_opening(double opening_m) noexcept {
    opening_m_.store(opening_m, std::memory_order_relaxed);
  }

 private:
  const config::RobotConfig& robot_;
  control::SceneCheck check_;
  std::atomic<double> clearance_m_;
  std::atomic<double> opening_m_;
};

/// The jogs a guard stopped short of the scene: how many, and the last one's pair.
struct JogStops {
  std::uint64_t count = 0;
  const char* part = "";
  const char* obstacle = "";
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
  /// Cycles of the look-ahead of the predictive check (the jog may speed up for that long before
  /// the next check sees it).
  static constexpr int kLookaheadCycles = 2;
  /// The predictive check (nullptr: none). Set-up thread, before the controller starts.
  void set_guard(JogGuard* guard) noexcept { guard_ = guard; }
  /// The jogs stopped short so far (any thread).
  [[nodiscard]] JogStops stops() const noexcept {
    return {stop_count_.load(std::memory_order_acquire), stop_part_.load(std::memory_order_relaxed),
            stop_obstacle_.load(std::memory_order_relaxed)};
  }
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
  /// False when braking from kLookaheadCycles on at velocity v would not stay clear.
  bool braking_path_clear(const kinematics::JointVector& v) noexcept;

  control::CycleHook* next_ = nullptr;
  JogGuard* guard_ = nullptr;
  std::atomic<std::uint64_t> stop_count_{0};
  std::atomic<const char*> stop_part_{""};
  std::atomic<const char*> stop_obstacle_{""};
  bool blocked_ = false;  // control thread: the last check stopped the jog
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
