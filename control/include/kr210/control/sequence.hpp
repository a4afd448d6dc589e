#pragma once
/// Motion sequences for the pick-and-place task: queue steps, plan them all up front (set-up
/// thread, allocates), then run them on the control thread with SequenceRunner (noexcept,
/// allocation free).

#include "kr210/control/lin.hpp"
#include "kr210/control/phase.hpp"
#include "kr210/control/trajectory.hpp"
#include "kr210/hal/hardware.hpp"

#include <string>
#include <vector>

namespace kr210::control {

struct SequencePlan {
  PlanStatus status = PlanStatus::ok;
  int failed_step = -1;       ///< index of the first step that cannot be done; -1 on ok
  Phase phase = Phase::idle;  ///< that step's phase
  std::string reason;
  /// LIN steps whose speed was lowered to keep the joint velocity/acceleration limits.
  int speed_reduced_steps = 0;
  [[nodiscard]] bool ok() const noexcept { return status == PlanStatus::ok; }
};

/// A list of steps. Building and planning allocate (not real-time). Copyable.
class MotionSequence {
 public:
  enum class StepKind : std::uint8_t { ptp, ptp_to_pose, lin, wait, gripper };

  struct Step {
    StepKind kind = StepKind::wait;
    Phase phase = Phase::idle;
    JointVector joint_target = JointVector::Zero();
    Pose pose_target = Pose::Identity();
    double wait_s = 0.0;
    double blend_s = 0.0;  ///< approximate positioning: hand over this long before the end
    bool blended = false;  ///< plan(): the step was handed over early (its trajectory truncated)
    hal::GripperAction gripper = hal::GripperAction::hold;
    Trajectory trajectory;  ///< filled by plan() for motion steps
  };

  /// blend_s > 0 asks for approximate positioning (as KUKA's C_PTP): when the next step is a PTP
  /// too, this one hands over to it up to blend_s (at most half its duration) before its end,
  /// and the next PTP starts from that moving state, so the robot passes near the target without
  /// stopping. The blended path is what the step trajectories hold (what a clearance check
  /// samples). Where the handover cannot be planned within the limits the step stops exactly.
  void add_ptp(const JointVector& target, Phase phase, double blend_s = 0.0);
  /// PTP to the IK solution (within limits) nearest the previous step's target joints.
  void add_ptp_to_pose(const Pose& target, Phase phase, double blend_s = 0.0);
  void add_lin(const Pose& target, Phase phase);
  void add_wait(double duration_s, Phase phase);
  void add_gripper(hal::GripperAction action, Phase phase);
  void clear();

  /// Plans every step from start_q, each from the previous step's end, at rest (or moving, after
  /// a blended PTP). On failure names the first failing step; the sequence is then not runnable.
  /// Allocates.
  [[nodiscard]] SequencePlan plan(const RobotModel& model, const JointVector& start_q,
                                  double speed_fraction, double period_s);

  [[nodiscard]] bool planned() const noexcept { return planned_; }
  [[nodiscard]] int size() const noexcept { return static_cast<int>(steps_.size()); }
  [[nodiscard]] const Step& step(int i) const noexcept { return steps_[i]; }
  [[nodiscard]] const JointVector& start_q() const noexcept { return start_q_; }
  [[nodiscard]] const JointVector& end_q() const noexcept { return end_q_; }
  /// Sum of the motion and wait durations (gripper steps excluded: they end on feedback).
  [[nodiscard]] double motion_duration_s() const noexcept;

 private:
  /// Plans step `index` (a PTP) from the state `blend_s` before the end of step index - 1 when
  /// that one is a blended PTP; truncates it there. False (nothing changed) when not blended.
  bool try_blend_into(int index, const JointLimits& limits, double speed_fraction);

  std::vector<Step> steps_;
  bool planned_ = false;
  JointVector start_q_ = JointVector::Zero();
  JointVector end_q_ = JointVector::Zero();
};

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
