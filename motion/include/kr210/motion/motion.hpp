#pragma once
/// kr210::motion, the front door. Depends on kr210::kinematics and Eigen only.
///
/// - plan_ptp:  synchronised jerk-limited joint move from any state to a target at rest, each
///              axis time-optimal within its position limits; PtpOptions adds a minimum
///              duration, PtpRefusal names the joint and the reason of a refusal
///              (noexcept, allocation free: may run on the control thread).
/// - plan_stop: jerk-limited stop to rest in the shortest time the limits allow
///              (noexcept, allocation free: the safety layer plans it on the control thread).
/// - plan_lin:  straight-line Cartesian move, every sample IK-checked at plan time (allocates).
/// - Trajectory::sample: position, velocity, acceleration and jerk at time t (noexcept,
///              allocation free).
/// - MotionSequence: queue and plan a list of steps up front (the controller's SequenceRunner,
///              kr210::control, runs it per cycle).
///
/// Units: rad, rad/s, rad/s^2, rad/s^3, m, s. Limits come from kinematics::RobotModel::limits.

#include "kr210/motion/lin.hpp"
#include "kr210/motion/phase.hpp"
#include "kr210/motion/scurve.hpp"
#include "kr210/motion/sequence.hpp"
#include "kr210/motion/trajectory.hpp"
