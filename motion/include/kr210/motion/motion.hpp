#pragma once
/// kr210::motion motion, the front door.
///
/// - plan_ptp:  synchronised jerk-limited joint move from any state to a target at rest
///              (noexcept, allocation free: may run on the control thread).
/// - plan_stop: jerk-limited stop to rest in the shortest time the limits allow
///              (noexcept, allocation free: the safety layer plans it on the control thread).
/// - plan_lin:  straight-line Cartesian move, every sample IK-checked at plan time (allocates).
/// - Trajectory::sample: the setpoint at time t (noexcept, allocation free).
/// - MotionSequence / SequenceRunner: queue and plan a pick-and-place up front, run it per cycle.
///
/// Units: rad, rad/s, rad/s^2, rad/s^3, m, s. Limits come from kinematics::RobotModel::limits.

#include "kr210/motion/lin.hpp"
#include "kr210/motion/phase.hpp"
#include "kr210/motion/scurve.hpp"
#include "kr210/motion/sequence.hpp"
#include "kr210/motion/trajectory.hpp"
