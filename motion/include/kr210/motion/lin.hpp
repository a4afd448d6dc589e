#pragma once
/// LIN: straight-line Cartesian motion, planned and checked in full before it runs.
/// Planning allocates and is not real-time; the result is a Trajectory table sampled on the cycle.

#include "kr210/motion/trajectory.hpp"

#include <string>

namespace kr210::motion {

/// Cartesian limits of a LIN (and a CIRC) at 100 % speed. A TCP speed in m/s is these limits
/// with velocity_m_s (and angular_velocity_rad_s) lowered and speed fraction 1. The path parameter
/// u in [0, 1] follows a 1-D jerk-limited profile whose limits are the tighter of translation (over
/// the line length) and rotation (over the slerp angle), so neither the gripper point nor its
/// orientation exceeds them.
struct LinLimits {
  double velocity_m_s = 2.0;  ///< gripper point speed along the line
  double acceleration_m_s2 = 5.0;
  double jerk_m_s3 = 25.0;
  double angular_velocity_rad_s = 2.0;  ///< orientation rate along the slerp
  double angular_acceleration_rad_s2 = 5.0;
  double angular_jerk_rad_s3 = 25.0;
  /// Samples with manipulability below this are refused as singular (KR210: 0.02 is |q5| of
  /// about 0.3 degrees at the wrist singularity; 2.9 at q5 = 0.8 rad).
  double min_manipulability = 0.02;
  /// A joint step between samples above this [rad] is an IK branch change: refused.
  double max_joint_step_rad = 0.1;
  /// Lowest speed fraction the automatic speed reduction may go to before refusing.
  double min_speed_fraction = 0.01;
  /// Most samples a LIN table may hold (at 1 ms: 10 min): a longer line (a tiny speed) is refused
  /// as invalid_input instead of allocating without bound.
  long max_samples = 600000;
};

struct LinPlan {
  PlanStatus status = PlanStatus::invalid_input;
  std::string reason;          ///< empty on ok; otherwise what fails and where
  double fail_fraction = 0.0;  ///< path fraction u in [0, 1] of the failing sample
  bool speed_reduced = false;  ///< the path speed was lowered to keep joint vel/acc in limits
  double speed_fraction_used = 0.0;
  Trajectory trajectory;
};

/// Plans a LIN from FK(start_q) to `target`: position on the line, orientation by slerp, both by
/// the same path parameter; every sample (at period_s) solved by IK seeded with the previous
/// sample's joints. Refused unless every sample is reachable, within joint limits, away from
/// singularity, without joint jumps; joint velocity and acceleration (finite differences) over
/// their limits lower the speed (speed_reduced) instead. Allocates; not real-time.
[[nodiscard]] LinPlan plan_lin(const RobotModel& model, const JointVector& start_q,
                               const Pose& target, double speed_fraction, double period_s);
[[nodiscard]] LinPlan plan_lin(const RobotModel& model, const JointVector& start_q,
                               const Pose& target, double speed_fraction, double period_s,
                               const LinLimits& lin_limits);
/// The same for a tool: `target` is the TCP's pose in base_link, `tcp_in_gripper` the tool's TCP
/// in gripper_link (identity: the gripper, as above). The TCP moves on the line, and the
/// Cartesian limits apply to the TCP.
[[nodiscard]] LinPlan plan_lin(const RobotModel& model, const JointVector& start_q,
                               const Pose& target, double speed_fraction, double period_s,
                               const LinLimits& lin_limits, const Pose& tcp_in_gripper);

/// CIRC: a circular arc of the TCP from FK(start_q) through `via` (position only) to `target`,
/// the orientation slerped from the start's to the target's by the same path parameter, the TCP
/// speed along the arc limited as a LIN's; every sample IK-checked and refused or slowed as in
/// plan_lin (fail_fraction is the fraction of the arc). Three points that are (nearly) on one
/// line, or coincide, give no circle: invalid_input. Allocates; not real-time. (circ.cpp)
[[nodiscard]] LinPlan plan_circ(const RobotModel& model, const JointVector& start_q,
                                const Eigen::Vector3d& via, const Pose& target,
                                double speed_fraction, double period_s,
                                const LinLimits& lin_limits = LinLimits{},
                                const Pose& tcp_in_gripper = Pose::Identity());

}  // namespace kr210::motion
