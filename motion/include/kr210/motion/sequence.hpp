#pragma once
/// Motion sequences: queue steps, plan them all up front (set-up thread, allocates). The
/// controller runs a planned sequence per cycle (kr210::control::SequenceRunner).

#include "kr210/motion/lin.hpp"
#include "kr210/motion/phase.hpp"
#include "kr210/motion/trajectory.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace kr210::motion {

/// What a gripper step asks for. The sequence only carries it: the runner in kr210::control
/// commands the gripper and waits for its feedback.
enum class GripperAction : std::uint8_t { hold, open, close };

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
    GripperAction gripper = GripperAction::hold;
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
  void add_gripper(GripperAction action, Phase phase);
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

}  // namespace kr210::motion
