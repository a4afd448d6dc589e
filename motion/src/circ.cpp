// CIRC planning: the TCP on the circle through start, auxiliary point and end, orientation by
// slerp; sampled, IK-checked and slowed exactly as a LIN (cartesian_path.hpp, lin.cpp).
#include "kr210/motion/lin.hpp"

#include "cartesian_path.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <algorithm>
#include <cmath>

namespace kr210::motion {
namespace {

/// Shortest chord and smallest sine of the angle at the start accepted [m, -]: below them the
/// three points give no circle worth the name (a radius of kilometres, or no plane).
constexpr double kMinChordM = 1e-4;
constexpr double kMinSine = 1e-6;

struct ArcPath final : detail::CartesianPath {
  Eigen::Vector3d center;
  Eigen::Vector3d e1;  ///< centre to start, unit
  Eigen::Vector3d e2;  ///< in the plane, 90 deg ahead of e1 in the direction of travel
  double radius_m = 0.0;
  double sweep_rad = 0.0;  ///< start to end, in (0, 2 pi)
  Eigen::Quaterniond r0;
  Eigen::Quaterniond r1;
  Pose at(double u) const override {
    Pose pose = Pose::Identity();
    pose.linear() = r0.slerp(u, r1).toRotationMatrix();
    const double phi = u * sweep_rad;
    pose.translation() = center + radius_m * (std::cos(phi) * e1 + std::sin(phi) * e2);
    return pose;
  }
};

}  // namespace

LinPlan plan_circ(const RobotModel& model, const JointVector& start_q, const Eigen::Vector3d& via,
                  const Pose& target, double speed_fraction, double period_s, const LinLimits& ll,
                  const Pose& tcp_in_gripper) {
  if (auto refusal =
          detail::check_cartesian_inputs(model, start_q, target, speed_fraction, period_s)) {
    return std::move(*refusal);
  }
  if (!via.allFinite() || !tcp_in_gripper.matrix().allFinite()) {
    return detail::refuse(PlanStatus::invalid_input,
                          "the auxiliary point or the tool frame is "
                          "not finite",
                          0.0);
  }
  const Pose start_tcp = kinematics::forward(model, start_q) * tcp_in_gripper;
  const Eigen::Vector3d p0 = start_tcp.translation();
  const Eigen::Vector3d p2 = target.translation();
  const Eigen::Vector3d u = via - p0;
  const Eigen::Vector3d v = p2 - p0;
  const Eigen::Vector3d w = u.cross(v);
  const double chord = std::min({u.norm(), v.norm(), (p2 - via).norm()});
  if (!(chord >= kMinChordM) || !(w.norm() >= kMinSine * u.norm() * v.norm())) {
    return detail::refuse(
        PlanStatus::invalid_input,
        detail::format("start, auxiliary point and end give no circle (shortest distance between "
                       "them %.6f m, sine of their angle %.2e): three distinct points not on one "
                       "line are needed",
                       chord, w.norm() / std::max(u.norm() * v.norm(), 1e-300)),
        0.0);
  }
  // Circumcentre relative to p0: ((|u|^2 v - |v|^2 u) x w) / (2 |w|^2).
  const Eigen::Vector3d c =
      (u.squaredNorm() * v - v.squaredNorm() * u).cross(w) / (2.0 * w.squaredNorm());
  ArcPath path;
  path.noun = "arc";
  path.center = p0 + c;
  path.radius_m = c.norm();
  path.e1 = -c / path.radius_m;
  // (via - p0) x (end - p0) is the normal about which start -> via -> end turns positively.
  path.e2 = w.normalized().cross(path.e1);
  const Eigen::Vector3d to_end = p2 - path.center;
  double sweep = std::atan2(to_end.dot(path.e2), to_end.dot(path.e1));
  if (sweep <= 0.0) {
    sweep += 2.0 * kinematics::kPi;
  }
  path.sweep_rad = sweep;
  path.r0 = Eigen::Quaterniond(start_tcp.rotation()).normalized();
  path.r1 = Eigen::Quaterniond(target.rotation()).normalized();
  if (path.r0.dot(path.r1) < 0.0) {
    path.r1.coeffs() = -path.r1.coeffs();  // the short way round
  }
  path.length_m = path.radius_m * path.sweep_rad;
  path.angle_rad = path.r0.angularDistance(path.r1);
  return detail::plan_cartesian(model, start_q, path, tcp_in_gripper, speed_fraction, period_s, ll);
}

}  // namespace kr210::motion
