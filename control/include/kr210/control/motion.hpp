#pragma once
/// The motion library (kr210::motion) under the names the controller uses: kr210::control code
/// says Trajectory, plan_ptp, MotionSequence, Phase as before the library was split off.

#include "kr210/motion/motion.hpp"

namespace kr210::control {

using kinematics::JointLimits;
using kinematics::JointVector;
using kinematics::kNumJoints;
using kinematics::Pose;
using kinematics::RobotModel;
using motion::AxisLimits;
using motion::AxisProfile;
using motion::AxisState;
using motion::JointState;
using motion::kPhaseCount;
using motion::LinLimits;
using motion::LinPlan;
using motion::MotionSequence;
using motion::Phase;
using motion::phase_name;
using motion::plan_lin;
using motion::plan_ptp;
using motion::plan_stop;
using motion::PlanStatus;
using motion::SequencePlan;
using motion::to_string;  // PlanStatus, beside control's own to_string overloads
using motion::Trajectory;

}  // namespace kr210::control
