#pragma once
/// The loopback backend: an ideal machine whose measured state follows the command exactly, like
/// ros2_control's mock hardware. It lets the controller, the safety supervisor and the jitter
/// measurement run without a simulator or a bus, and it carries fault-injection hooks for tests.
///
/// Threads: lifecycle calls on a non-real-time thread; read/write on the control thread. The
/// injection setters may be called from any thread at any time (they are lock-free atomics), so
/// a test can break the machine while the loop runs.

#include "kr210/hal/hardware.hpp"

#include <atomic>
#include <chrono>

namespace kr210::hal {

class LoopbackHardware final : public HardwareInterface {
 public:
  /// `initial_position_rad` is what the machine "measures" before the first command.
  explicit LoopbackHardware(const JointVector& initial_position_rad = JointVector::Zero());

  [[nodiscard]] const char* name() const noexcept override { return "loopback"; }

  [[nodiscard]] Status configure() override;
  [[nodiscard]] Status activate() override;
  [[nodiscard]] Status deactivate() override;
  [[nodiscard]] Status shutdown() override;

  /// state = last written command (+ injected offset); velocity = commanded feed-forward;
  /// stamp = `time` unless frozen. Gripper: a new open/close reports done = false for one read,
  /// then done with the opening given to set_gripper_range (close: holding, see
  /// set_holds_on_close).
  [[nodiscard]] ReturnType read(Duration time, Duration period) noexcept override;
  /// Latches the command; it becomes the measured state at the next read.
  [[nodiscard]] ReturnType write(Duration time, Duration period) noexcept override;

  // ---- Fault injection (any thread) ----
  /// read() returns error with `reason` (a string literal or storage that outlives the fault) as
  /// error_message(), until cleared with nullptr.
  void inject_read_error(const char* reason) noexcept { read_error_.store(reason); }
  /// write() returns error with `reason`, until cleared with nullptr.
  void inject_write_error(const char* reason) noexcept { write_error_.store(reason); }
  /// The feedback stamp stops advancing (a drive that stopped answering) while true.
  void freeze_stamp(bool frozen) noexcept { freeze_stamp_.store(frozen); }
  /// Measured position of `joint` (0-based) reads NaN while true.
  void inject_nan(int joint, bool enabled) noexcept { nan_joint_.store(enabled ? joint : -1); }
  /// Added to the measured position of `joint` (0-based) [rad]; 0 clears.
  void set_position_offset(int joint, double offset_rad) noexcept;
  /// Each read() busy-waits this long first (makes a cycle overrun on purpose); 0 clears.
  void inject_read_delay(std::chrono::nanoseconds delay) noexcept {
    delay_ns_.store(delay.count());
  }
  /// Whether a close ends holding an object (default true: an ideal grasp); false = closes on
  /// nothing (the sequence runner then reports grasp_missed).
  void set_holds_on_close(bool holds) noexcept { holds_on_close_.store(holds); }
  /// Gripper opening reported for open and close [m].
  void set_gripper_range(double open_m, double closed_m) noexcept;
  /// Gives the ideal machine brakes (before configure; set-up thread): request_hold() then works,
  /// engaging takes `engage_cycles` writes, releasing `release_cycles`; while not released the
  /// position stays where it was held (velocity 0, drives reported disabled while held), and a
  /// command that differs from it is counted (moves_against_brake()). `hold_after_s` > 0 makes
  /// hold_after_s() ask the controller to hold after that standstill, as can.yaml would.
  void enable_hold(int engage_cycles, int release_cycles, double hold_after_s = 0.0) noexcept;

  [[nodiscard]] bool supports_hold() const noexcept override { return hold_supported_; }
  [[nodiscard]] double hold_after_s() const noexcept override { return hold_after_s_; }
  [[nodiscard]] bool request_hold(bool hold) noexcept override;
  [[nodiscard]] HoldState hold_state() const noexcept override { return hold_state_; }

  // ---- Observation (any thread; counters are relaxed atomics) ----
  [[nodiscard]] std::uint64_t reads() const noexcept { return reads_.load(); }
  [[nodiscard]] std::uint64_t writes() const noexcept { return writes_.load(); }
  [[nodiscard]] bool active() const noexcept { return active_.load(); }
  /// Writes whose command differed (> 1e-9 rad) from the held position while the brakes were not
  /// released: a controller that moves against a closed brake.
  [[nodiscard]] std::uint64_t moves_against_brake() const noexcept {
    return moves_against_brake_.load();
  }
  /// Holds entered (engaging started) and releases completed since configure.
  [[nodiscard]] std::uint64_t holds() const noexcept { return holds_.load(); }
  [[nodiscard]] std::uint64_t releases() const noexcept { return releases_.load(); }

 private:
  JointVector initial_position_rad_;
  JointCommand latched_{};  // the last written command, control thread only
  std::atomic<const char*> read_error_{nullptr};
  std::atomic<const char*> write_error_{nullptr};
  std::atomic<bool> freeze_stamp_{false};
  std::atomic<int> nan_joint_{-1};
  std::array<std::atomic<double>, kNumJoints> offset_rad_{};
  std::atomic<std::int64_t> delay_ns_{0};
  std::atomic<double> gripper_open_m_{0.14};
  std::atomic<double> gripper_closed_m_{0.08};
  std::atomic<bool> holds_on_close_{true};
  GripperCommand latched_gripper_{};  // last open/close written, control thread only
  int gripper_busy_cycles_ = 0;
  std::atomic<std::uint64_t> reads_{0};
  std::atomic<std::uint64_t> writes_{0};
  std::atomic<bool> active_{false};
  bool configured_ = false;
  // Brakes (enable_hold); the state is the control thread's.
  bool hold_supported_ = false;
  int engage_cycles_ = 0;
  int release_cycles_ = 0;
  double hold_after_s_ = 0.0;
  HoldState hold_state_ = HoldState::released;
  bool hold_wanted_ = false;
  int hold_cycles_ = 0;  // writes spent in engaging / releasing
  JointVector held_position_rad_ = JointVector::Zero();
  std::atomic<std::uint64_t> moves_against_brake_{0};
  std::atomic<std::uint64_t> holds_{0};
  std::atomic<std::uint64_t> releases_{0};
};

}  // namespace kr210::hal
