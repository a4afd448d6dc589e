// LIN planning: a 1-D jerk-limited profile of the path parameter, every sample solved by IK and
// checked before anything moves.
#include "kr210/motion/lin.hpp"

#include "kr210/kinematics/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace kr210::motion {

namespace {

std::string format(const char* fmt, double a = 0.0, double b = 0.0, double c = 0.0, double d = 0.0,
                   double e = 0.0) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, fmt, a, b, c, d, e);
  return buffer;
}

LinPlan refuse(PlanStatus status, std::string reason, double fraction) {
  LinPlan plan;
  plan.status = status;
  plan.reason = std::move(reason);
  plan.fail_fraction = fraction;
  return plan;
}

/// Path parameter u in [0, 1]: position along the line and slerp fraction.
struct LinePath {
  Eigen::Vector3d p0;
  Eigen::Vector3d p1;
  Eigen::Quaterniond r0;
  Eigen::Quaterniond r1;
  Pose at(double u) const {
    Pose pose = Pose::Identity();
    pose.linear() = r0.slerp(u, r1).toRotationMatrix();
    pose.translation() = p0 + u * (p1 - p0);
    return pose;
  }
};

/// What a pass over the samples found.
struct Pass {
  PlanStatus status = PlanStatus::ok;
  std::string reason;
  double fail_fraction = 0.0;
  double velocity_ratio = 0.0;      ///< max over joints and samples of |qd| / limit
  double acceleration_ratio = 0.0;  ///< the same for |qdd|
  int worst_joint = 0;
  double worst_fraction = 0.0;  ///< path fraction of the worst velocity or acceleration
  std::vector<JointState> table;
};

Pass sample_path(const RobotModel& model, const JointVector& start_q, const LinePath& path,
                 const AxisProfile& profile, double period_s, const LinLimits& ll) {
  Pass pass;
  const double T = profile.duration_s();
  const auto n = static_cast<std::size_t>(std::ceil(T / period_s - 1e-9));
  pass.table.resize(n + 1);
  pass.table[0].q = start_q;
  kinematics::IkResult ik;
  const kinematics::InverseKinematics solver(model);  // one per pass: the model's part done once
  const JointLimits& lim = model.limits;
  for (std::size_t k = 1; k <= n; ++k) {
    const double u = profile.sample(static_cast<double>(k) * period_s).p;
    const Pose pose = path.at(u);
    const JointVector& seed = pass.table[k - 1].q;
    const kinematics::IkStatus status = solver.solve(pose, seed, ik);
    const Eigen::Vector3d x = pose.translation();
    if (status != kinematics::IkStatus::ok || ik.count == 0) {
      pass.status = PlanStatus::unreachable;
      pass.reason = format("path point at %.1f %% of the line (%.3f, %.3f, %.3f) m is out of reach",
                           100.0 * u, x.x(), x.y(), x.z());
      pass.fail_fraction = u;
      return pass;
    }
    const std::optional<int> best = kinematics::select_nearest(model, ik, seed);
    if (!best) {
      // Name the joint that the solution nearest the seed has furthest beyond its limits.
      int nearest = 0;
      for (int c = 1; c < ik.count; ++c) {
        if ((ik.solutions[c].q - seed).norm() < (ik.solutions[nearest].q - seed).norm()) {
          nearest = c;
        }
      }
      int joint = 0;
      double excess = -1e300;
      for (int i = 0; i < kNumJoints; ++i) {
        const double q = ik.solutions[nearest].q[i];
        const double e = std::max(lim.lower_rad[i] - q, q - lim.upper_rad[i]);
        if (e > excess) {
          excess = e;
          joint = i;
        }
      }
      pass.status = PlanStatus::out_of_limits;
      pass.reason = format(
          "path point at %.1f %% of the line (%.3f, %.3f, %.3f) m needs a joint beyond its limits "
          "(joint %.0f)",
          100.0 * u, x.x(), x.y(), x.z(), joint + 1.0);
      pass.fail_fraction = u;
      return pass;
    }
    const kinematics::IkSolution& sol = ik.solutions[*best];
    const double w = kinematics::manipulability(model, sol.q);
    if (sol.singular || w < ll.min_manipulability) {
      pass.status = PlanStatus::singular;
      const double w_start = kinematics::manipulability(model, start_q);
      if (w_start < ll.min_manipulability) {
        // The start itself is singular (all-zero joints: joint 5 at 0 aligns joints 4 and 6): say
        // what to change rather than where.
        pass.reason = format(
            "the line starts at a singularity (manipulability %.2e at the start joints, joint 5 = "
            "%.3f rad): move joint 5 away from 0 first (e.g. plan ptp to the start joints with "
            "joint 5 = 0.5 rad, or --from with such joints), then plan the line from there",
            w_start, start_q[4]);
      } else {
        pass.reason = format(
            "path point at %.1f %% of the line (%.3f, %.3f, %.3f) m is at a singularity "
            "(manipulability %.2e): choose a target or a start whose line keeps joint 5 away "
            "from 0 and the wrist away from the axis of joint 1, or move there with plan ptp",
            100.0 * u, x.x(), x.y(), x.z(), w);
      }
      pass.fail_fraction = u;
      return pass;
    }
    const JointVector step = sol.q - seed;
    int joint = 0;
    const double jump = step.cwiseAbs().maxCoeff(&joint);
    if (jump > ll.max_joint_step_rad) {
      pass.status = PlanStatus::joint_jump;
      pass.reason = format(
          "joint %.0f would jump by %.3f rad between samples at %.1f %% of the line (IK branch "
          "change near a singularity)",
          joint + 1.0, jump, 100.0 * u);
      pass.fail_fraction = u;
      return pass;
    }
    pass.table[k].q = sol.q;
  }
  // Velocity and acceleration by central differences; at rest at both ends.
  const double h = period_s;
  for (std::size_t k = 1; k < n; ++k) {
    JointState& s = pass.table[k];
    s.qd = (pass.table[k + 1].q - pass.table[k - 1].q) / (2.0 * h);
    s.qdd = (pass.table[k + 1].q - 2.0 * s.q + pass.table[k - 1].q) / (h * h);
  }
  for (std::size_t k = 0; k <= n; ++k) {
    const JointState& s = pass.table[k];
    for (int i = 0; i < kNumJoints; ++i) {
      const double rv = std::fabs(s.qd[i]) / lim.velocity_rad_s[i];
      const double ra = std::fabs(s.qdd[i]) / lim.acceleration_rad_s2[i];
      if (std::max(rv, ra) > std::max(pass.velocity_ratio, pass.acceleration_ratio)) {
        pass.worst_joint = i;
        pass.worst_fraction = profile.sample(static_cast<double>(k) * period_s).p;
      }
      pass.velocity_ratio = std::max(pass.velocity_ratio, rv);
      pass.acceleration_ratio = std::max(pass.acceleration_ratio, ra);
    }
  }
  return pass;
}

}  // namespace

LinPlan plan_lin(const RobotModel& model, const JointVector& start_q, const Pose& target,
                 double speed_fraction, double period_s) {
  return plan_lin(model, start_q, target, speed_fraction, period_s, LinLimits{});
}

LinPlan plan_lin(const RobotModel& model, const JointVector& start_q, const Pose& target,
                 double speed_fraction, double period_s, const LinLimits& ll) {
  if (!start_q.allFinite() || !target.matrix().allFinite()) {
    return refuse(PlanStatus::invalid_input, "start joints or target pose is not finite", 0.0);
  }
  if (!(speed_fraction > 0.0 && speed_fraction <= 1.0)) {
    return refuse(PlanStatus::invalid_input,
                  format("speed fraction %.3f outside (0, 1]", speed_fraction), 0.0);
  }
  if (!(period_s > 0.0 && period_s <= 1.0)) {
    return refuse(PlanStatus::invalid_input, format("period %.6f s outside (0, 1] s", period_s),
                  0.0);
  }
  const JointLimits& lim = model.limits;
  for (int i = 0; i < kNumJoints; ++i) {
    if (start_q[i] < lim.lower_rad[i] || start_q[i] > lim.upper_rad[i]) {
      return refuse(PlanStatus::invalid_input,
                    format("start joint %.0f = %.4f rad is outside [%.4f, %.4f]", i + 1.0,
                           start_q[i], lim.lower_rad[i], lim.upper_rad[i]),
                    0.0);
    }
  }
  const Pose start_pose = kinematics::forward(model, start_q);
  LinePath path;
  path.p0 = start_pose.translation();
  path.p1 = target.translation();
  path.r0 = Eigen::Quaterniond(start_pose.rotation()).normalized();
  path.r1 = Eigen::Quaterniond(target.rotation()).normalized();
  if (path.r0.dot(path.r1) < 0.0) {
    path.r1.coeffs() = -path.r1.coeffs();  // the short way round
  }
  const double length_m = (path.p1 - path.p0).norm();
  const double angle_rad = path.r0.angularDistance(path.r1);

  LinPlan plan;
  if (length_m < 1e-9 && angle_rad < 1e-9) {
    plan.status = PlanStatus::ok;
    plan.speed_fraction_used = speed_fraction;
    plan.trajectory.set_rest(start_q);
    return plan;
  }
  // Limits of u: the tighter of translation over the length and rotation over the angle.
  auto u_limit = [&](double linear, double angular) {
    double l = 1e300;
    if (length_m > 1e-9) {
      l = std::min(l, linear / length_m);
    }
    if (angle_rad > 1e-9) {
      l = std::min(l, angular / angle_rad);
    }
    return l;
  };
  const AxisLimits base{u_limit(ll.velocity_m_s, ll.angular_velocity_rad_s),
                        u_limit(ll.acceleration_m_s2, ll.angular_acceleration_rad_s2),
                        u_limit(ll.jerk_m_s3, ll.angular_jerk_rad_s3)};
  double s = speed_fraction;
  for (int attempt = 0; attempt < 12; ++attempt) {
    const AxisLimits ul{base.velocity * s, base.acceleration * s * s, base.jerk * s * s * s};
    AxisProfile profile;
    if (plan_axis_fastest(ul, {0.0, 0.0, 0.0}, 1.0, profile) != ScurveStatus::ok) {
      return refuse(PlanStatus::invalid_input, "Cartesian limits must be positive", 0.0);
    }
    // The table holds one sample per period: bound it, so that a tiny speed cannot ask for an
    // allocation the machine does not have.
    const double samples = profile.duration_s() / period_s;
    if (!(samples <= static_cast<double>(ll.max_samples))) {
      return refuse(
          PlanStatus::invalid_input,
          format("the line would take %.0f s at %.3f %% speed, more than %.0f samples of "
                 "%.4f s: raise the speed",
                 profile.duration_s(), 100.0 * s, static_cast<double>(ll.max_samples), period_s),
          0.0);
    }
    Pass pass = sample_path(model, start_q, path, profile, period_s, ll);
    if (pass.status != PlanStatus::ok) {
      return refuse(pass.status, std::move(pass.reason), pass.fail_fraction);
    }
    if (pass.velocity_ratio <= 1.0 && pass.acceleration_ratio <= 1.0) {
      plan.status = PlanStatus::ok;
      plan.speed_reduced = s < speed_fraction;
      plan.speed_fraction_used = s;
      plan.trajectory.set_table(std::move(pass.table), period_s);
      return plan;
    }
    // Joint velocity scales with s, acceleration with s^2 along the same path.
    const double factor =
        0.99 * std::min(1.0 / pass.velocity_ratio, 1.0 / std::sqrt(pass.acceleration_ratio));
    const double next = s * std::min(factor, 0.99);
    if (next < ll.min_speed_fraction) {
      return refuse(PlanStatus::singular,
                    format("joint %.0f would exceed its velocity or acceleration limit even at "
                           "%.1f %% speed (path too near a singularity)",
                           pass.worst_joint + 1.0, 100.0 * ll.min_speed_fraction),
                    pass.worst_fraction);
    }
    s = next;
  }
  return refuse(PlanStatus::infeasible, "speed reduction did not converge", 0.0);
}

}  // namespace kr210::motion
