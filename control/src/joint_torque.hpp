#pragma once
// Joint torques a planned motion asks of the drives, from the robot description's rigid links
// (mass, centre of mass, inertia of config/kr210.yaml): the pick-and-place planner checks its
// sequence against the drives' torque limits, so that the arm can follow it (a drive at its
// torque limit lags and trips the following-error check). Internal to control.

#include "kr210/config/frames.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/motion/trajectory.hpp"

namespace kr210::control::detail {

/// Newton-Euler over the URDF chain (fixed base, gravity -z), with the links' accelerations from
/// central differences about each sample. noexcept, no allocation.
class JointTorques {
 public:
  explicit JointTorques(const config::RobotConfig& robot) noexcept : robot_(robot) {}

  /// A load on the flange (a tool's payload, config/frames.hpp) carried from now on; mass 0
  /// removes it. Set-up thread.
  void set_payload(const config::Payload& payload) noexcept { payload_ = payload; }

  /// Torque [N m] of each arm joint at time t of `trajectory` (t clamped into it).
  [[nodiscard]] kinematics::JointVector at(const motion::Trajectory& trajectory,
                                           double t_s) const noexcept;
  /// The same, and the part of it that holds the arm against gravity (at rest there).
  [[nodiscard]] kinematics::JointVector at(const motion::Trajectory& trajectory, double t_s,
                                           kinematics::JointVector& gravity_nm) const noexcept;

 private:
  const config::RobotConfig& robot_;
  config::Payload payload_{};
};

/// The largest |torque| / limit over a trajectory sampled every step_s, and where.
struct TorquePeak {
  double ratio = 0.0;  ///< |torque| / limit of the worst joint
  int joint = -1;      ///< 0-based
  double t_s = 0.0;
  double torque_nm = 0.0;
  /// The largest time scale s <= 1 (speed fraction factor) at which the same motion keeps
  /// every joint within budget * limit at the samples (0: gravity alone exceeds it).
  double max_speed_scale = 1.0;
};
[[nodiscard]] TorquePeak torque_peak(const JointTorques& torques,
                                     const motion::Trajectory& trajectory,
                                     const kinematics::JointVector& limit_nm, double budget,
                                     double step_s) noexcept;

}  // namespace kr210::control::detail
