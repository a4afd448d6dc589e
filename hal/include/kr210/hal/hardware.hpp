#pragma once
/// kr210::hal, the front door: one interface for the robot's hardware, in the shape of
/// ros2_control's SystemInterface without its strings.
///
/// Lifecycle calls (configure, activate, deactivate, shutdown) run on a non-real-time thread, may
/// allocate and fail with a message. Cycle calls (read, write) run on the control thread only: they
/// are noexcept, never allocate, never block, and return a ReturnType.
///
/// Data exchange goes through the state and command members of this base class: `read` fills
/// state(), the controller fills command() and then calls `write`.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace kr210::hal {

inline constexpr int kNumJoints = 6;
using JointVector = Eigen::Matrix<double, kNumJoints, 1>;
using Duration = std::chrono::nanoseconds;  ///< time since the loop started, and periods

enum class ReturnType : std::uint8_t { ok, error, deactivate };

enum class DriveStatus : std::uint8_t { unknown, disabled, enabled, fault };

/// Holding the arm on its brakes with the drives disabled (can.yaml `hold_with_brake`):
/// released (drives enabled, brakes open, commands followed), engaging (brakes closing while the
/// drives still hold position), held (brakes closed, drives disabled), releasing (drives enabled
/// again and holding, brakes opening). Anything but released: the backend holds the arm itself
/// and does not follow command().position.
enum class HoldState : std::uint8_t { released, engaging, held, releasing };
[[nodiscard]] const char* to_string(HoldState s) noexcept;

struct JointState {
  JointVector position_rad = JointVector::Zero();
  JointVector velocity_rad_s = JointVector::Zero();
  JointVector effort_nm = JointVector::Zero();
  bool effort_valid = false;
  std::array<DriveStatus, kNumJoints> drive{};
  /// Time [loop clock] of the newest feedback in this state; the safety watchdog checks it.
  Duration stamp{0};
};

struct JointCommand {
  JointVector position_rad = JointVector::Zero();
  JointVector velocity_ff_rad_s = JointVector::Zero();
};

enum class GripperAction : std::uint8_t { hold, open, close };

struct GripperCommand {
  GripperAction action = GripperAction::hold;
  double max_force_n = 100.0;  ///< force limit while closing
};

struct GripperState {
  double opening_m = 0.0;  ///< inner gap between the fingers
  double force_n = 0.0;    ///< grip force measured (or estimated)
  bool done = false;       ///< the last open/close has finished (fingers stopped)
  bool holding = false;    ///< fingers stopped on an object (not closed on nothing)
};

/// A collision the backend detected (a simulator's contacts, a drive's collision detection), in
/// the newest feedback. Fixed-size names: filled on the control thread without allocating.
struct CollisionReport {
  bool active = false;          ///< a collision in the last read (cleared by the next read if none)
  std::uint64_t events = 0;     ///< collision onsets since configure (a contact that began)
  std::array<char, 32> part{};  ///< robot part, e.g. "link_3", "finger_left"
  std::array<char, 48> other{};  ///< what it hit: "shelf.board_2", "bin", "floor", "link_1"
  double depth_m = 0.0;          ///< deepest penetration seen in that contact [m]
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  ///< a contact point (base_link)
};

/// Result of a lifecycle call: ok, or a message a user can act on.
struct Status {
  bool ok = true;
  std::string message;
  static Status success() { return {}; }
  static Status failure(std::string why) { return {false, std::move(why)}; }
};

class HardwareInterface {
 public:
  HardwareInterface() = default;
  HardwareInterface(const HardwareInterface&) = delete;
  HardwareInterface& operator=(const HardwareInterface&) = delete;
  HardwareInterface(HardwareInterface&&) = delete;
  HardwareInterface& operator=(HardwareInterface&&) = delete;
  virtual ~HardwareInterface() = default;

  /// Short backend name ("loopback", "sim", "can").
  [[nodiscard]] virtual const char* name() const noexcept = 0;

  // Lifecycle: non-real-time thread.
  [[nodiscard]] virtual Status configure() = 0;
  /// After activate, state() holds the measured position and command() equals it (nothing jumps).
  [[nodiscard]] virtual Status activate() = 0;
  [[nodiscard]] virtual Status deactivate() = 0;
  [[nodiscard]] virtual Status shutdown() = 0;

  // Cycle: control thread only; noexcept, no allocation, no blocking.
  [[nodiscard]] virtual ReturnType read(Duration time, Duration period) noexcept = 0;
  [[nodiscard]] virtual ReturnType write(Duration time, Duration period) noexcept = 0;

  [[nodiscard]] const JointState& state() const noexcept { return state_; }
  [[nodiscard]] const GripperState& gripper_state() const noexcept { return gripper_state_; }
  [[nodiscard]] JointCommand& command() noexcept { return command_; }
  [[nodiscard]] GripperCommand& gripper_command() noexcept { return gripper_command_; }

  /// Ground truth of the manipulated object where the backend knows it (the simulator); false
  /// elsewhere. Control thread.
  [[nodiscard]] virtual bool object_pose(Eigen::Isometry3d& /*pose*/) const noexcept {
    return false;
  }

  // Holding on the brakes (control thread unless said otherwise). A backend without brakes it
  // can work keeps these defaults: supports_hold() false, and request_hold() refuses.

  /// Whether request_hold() works (the backend can engage brakes and disable its drives, and
  /// bring them back). Any thread, after configure().
  [[nodiscard]] virtual bool supports_hold() const noexcept { return false; }
  /// The standstill time [s] after which the backend's own configuration asks the controller to
  /// hold (can.yaml hold_with_brake / hold_after_s); 0 when it does not ask. Any thread.
  [[nodiscard]] virtual double hold_after_s() const noexcept { return 0.0; }
  /// true: engage the brakes, then disable the drives (engaging -> held); false: enable the
  /// drives, then release the brakes (releasing -> released). Progresses over the next
  /// read/write cycles; a drive that does not follow is an error of read(). Returns false when
  /// unsupported or not active. Between read and write.
  [[nodiscard]] virtual bool request_hold(bool /*hold*/) noexcept { return false; }
  /// Where the hold is (updated by read/write). After it returns to released, state() holds the
  /// measured position and the backend holds there until the next command.
  [[nodiscard]] virtual HoldState hold_state() const noexcept { return HoldState::released; }

  // Pacing: a backend whose hardware keeps the clock (RSI: the KR C4 sends every 4 or 12 ms and
  // expects the answer within that cycle) clocks the loop instead of clock_nanosleep. The other
  // backends keep these defaults and the loop keeps its own fixed rate.

  /// The backend's cycle [ns] when it paces the loop; 0 (the default) when it does not. The
  /// controller's period must equal it. Any thread, after configure().
  [[nodiscard]] virtual Duration paced_period() const noexcept { return Duration{0}; }
  /// Blocks the control thread until the backend's next cycle begins (a packet came) or
  /// `timeout` passed; `begin_ns` is CLOCK_MONOTONIC at the cycle's start (its receipt). The only
  /// blocking call of the interface; read() and write() of that cycle follow at once, and write()
  /// answers within the cycle. Returns false on timeout (the loop then still runs a cycle, so
  /// read() can report the silence). No allocation.
  [[nodiscard]] virtual bool wait_cycle(Duration /*timeout*/, std::int64_t& /*begin_ns*/) noexcept {
    return false;
  }

  /// After read() or write() returned error: whether the backend still follows command() on
  /// every drive but the faulted one (one drive's fault on a bus that still carries every frame),
  /// so the controller brings the others to rest on its jerk-limited stop instead of freezing
  /// them. Default false: the command is held. Control thread.
  [[nodiscard]] virtual bool commands_followed_after_error() const noexcept { return false; }

  // The crash stop: any thread, at any time, async-signal-safe where the backend allows (the
  // crash and signal handlers of kr210::control call it while the control thread may be anywhere).

  /// Halts the cycle for good first (cycle_halted(): from here on the backend's write path sends
  /// nothing that could enable a drive again; a Controller refuses to activate it), then stops the
  /// drives by the backend's own means, without the control loop (the `can` backend: quick stop,
  /// then disable voltage, from the master's own frames). True when it sent the drives anything;
  /// the default only halts (a backend with no drives of its own: loopback, sim).
  virtual bool emergency_stop() noexcept {
    halt_cycle();
    return false;
  }
  /// Whether emergency_stop() has halted this backend (any thread).
  [[nodiscard]] bool cycle_halted() const noexcept {
    return halted_.load(std::memory_order_seq_cst);
  }

  /// Collision detection of the backend, updated by read(); inactive where the backend has
  /// none (loopback). Control thread.
  [[nodiscard]] const CollisionReport& collision() const noexcept { return collision_; }

  /// Why the last read/write returned error (names the joint or node); empty when none.
  [[nodiscard]] const char* error_message() const noexcept { return error_.data(); }

 protected:
  /// Records the reason of an error without allocating (truncates past 255 characters).
  template <typename... Args>
  void set_error(const char* format, Args... args) noexcept {
    if constexpr (sizeof...(Args) == 0) {
      std::snprintf(error_.data(), error_.size(), "%s", format);
    } else {
      std::snprintf(error_.data(), error_.size(), format, args...);
    }
  }
  void clear_error() noexcept { error_[0] = '\0'; }
  /// The latch of emergency_stop() (async-signal-safe: one lock-free atomic store).
  void halt_cycle() noexcept { halted_.store(true, std::memory_order_seq_cst); }

  JointState state_{};
  JointCommand command_{};
  GripperState gripper_state_{};
  GripperCommand gripper_command_{};
  CollisionReport collision_{};

 private:
  std::array<char, 256> error_{};
  std::atomic<bool> halted_{false};
  static_assert(std::atomic<bool>::is_always_lock_free);
};

}  // namespace kr210::hal
