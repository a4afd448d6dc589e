#pragma once
/// Runs a planned motion::MotionSequence on the control thread (noexcept, allocation free): samples
/// each step's trajectory, commands the gripper over the HAL and checks its feedback.

#include "kr210/control/motion.hpp"
#include "kr210/hal/hardware.hpp"

#include <cstdint>

namespace kr210::control {

enum class RunnerStatus : std::uint8_t { idle, running, step_finished, done, failed };
[[nodiscard]] const char* to_string(RunnerStatus status) noexcept;

/// Why a runner failed.
enum class RunnerFailure : std::uint8_t {
  none,
  not_planned,      ///< started with a sequence that was not (successfully) planned
  gripper_timeout,  ///< a gripper step did not report done within gripper_timeout_s
  grasp_missed,     ///< a close step finished without holding an object (closed on nothing)
  object_lost,      ///< holding dropped to false while carrying (after a close, before an open)
};
[[nodiscard]] const char* to_string(RunnerFailure failure) noexcept;

/// Executes a planned MotionSequence on the control thread. The sequence must outlive the run
/// and stay unchanged. Rules:
/// - Motion steps sample their trajectory at t - step start; a step ends when its duration has
///   elapsed (the next starts at that instant, so no time is lost to the cycle grid; a motion
///   step that follows is sampled in that same cycle, so a blended handover does not lag).
/// - A wait step holds the last setpoint for its duration.
/// - A gripper step sends its action every cycle and ends when the gripper reports done after
///   having reported not-done at least once since the step began (the backend clears `done` when
///   it accepts a new open/close). No feedback within gripper_timeout_s fails the step.
/// - A close step expects an object: done without `holding` fails (grasp_missed). From a
///   successful close until the next open, `holding` turning false fails (object_lost).
/// - Outside gripper steps the last gripper action is sent again (hold before the first one).
/// - While waiting, after done and after a failure the last setpoint is held (velocity zero).
class SequenceRunner {
 public:
  SequenceRunner() = default;
  SequenceRunner(const SequenceRunner&) = delete;
  SequenceRunner& operator=(const SequenceRunner&) = delete;

  /// Starts at step 0 at time t_s. Allocation free.
  void start(const MotionSequence& planned, double t_s) noexcept;
  /// One control cycle at time t_s: writes the setpoint and the gripper command.
  /// Returns running, step_finished (a step ended this cycle, more follow), done or failed;
  /// idle (and writes nothing) before the first start().
  [[nodiscard]] RunnerStatus update(double t_s, const hal::GripperState& gripper,
                                    JointState& setpoint,
                                    hal::GripperCommand& gripper_command) noexcept;

  [[nodiscard]] int current_step() const noexcept { return step_; }
  [[nodiscard]] Phase current_phase() const noexcept;
  [[nodiscard]] double step_elapsed_s() const noexcept { return elapsed_s_; }
  [[nodiscard]] RunnerFailure failure() const noexcept { return failure_; }
  [[nodiscard]] RunnerStatus status() const noexcept { return status_; }

  double gripper_timeout_s = 5.0;  ///< per gripper step

 private:
  void begin_step(double t_s) noexcept;

  const MotionSequence* sequence_ = nullptr;
  int step_ = 0;
  double step_start_s_ = 0.0;
  double elapsed_s_ = 0.0;
  bool gripper_seen_busy_ = false;
  bool carrying_ = false;
  hal::GripperAction last_action_ = hal::GripperAction::hold;
  RunnerStatus status_ = RunnerStatus::idle;
  RunnerFailure failure_ = RunnerFailure::none;
  JointState hold_{};
};

}  // namespace kr210::control
