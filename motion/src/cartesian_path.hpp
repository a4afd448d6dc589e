#pragma once
// What LIN (lin.cpp) and CIRC (circ.cpp) share: a TCP path over a parameter u in [0, 1], planned
// by one 1-D jerk-limited profile of u with every sample IK-checked. Internal to kr210::motion.
#include "kr210/motion/lin.hpp"

#include <optional>
#include <string>

namespace kr210::motion::detail {

/// A TCP path in base_link: at(0) is the start, at(1) the end. length_m is the TCP's path
/// length and angle_rad the orientation's total turn, both proportional to u (the Cartesian
/// limits of the profile of u come from them).
struct CartesianPath {
  CartesianPath() = default;
  CartesianPath(const CartesianPath&) = default;
  CartesianPath& operator=(const CartesianPath&) = default;
  virtual ~CartesianPath() = default;
  [[nodiscard]] virtual Pose at(double u) const = 0;
  double length_m = 0.0;
  double angle_rad = 0.0;
  std::string noun = "path";  ///< "line", "arc": in refusal reasons
};

/// printf of up to five doubles into a string (refusal reasons).
std::string format(const char* fmt, double a = 0.0, double b = 0.0, double c = 0.0, double d = 0.0,
                   double e = 0.0);
LinPlan refuse(PlanStatus status, std::string reason, double fraction);

/// The refusal of non-finite inputs, a speed fraction outside (0, 1], a period outside (0, 1] s
/// or start joints beyond their limits; nothing when the inputs are good.
std::optional<LinPlan> check_cartesian_inputs(const RobotModel& model, const JointVector& start_q,
                                              const Pose& target, double speed_fraction,
                                              double period_s);

/// Plans `tcp_path` from start_q (whose TCP must be tcp_path.at(0)): the checks and the speed
/// reduction that plan_lin documents. `tcp_in_gripper`: the tool's TCP in gripper_link.
LinPlan plan_cartesian(const RobotModel& model, const JointVector& start_q,
                       const CartesianPath& tcp_path, const Pose& tcp_in_gripper,
                       double speed_fraction, double period_s, const LinLimits& ll);

}  // namespace kr210::motion::detail
