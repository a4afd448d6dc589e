// LIN planning: a 1-D jerk-limited profile of the path parameter, every sample solved by IK and
// checked before anything moves. CIRC (circ.cpp) plans its arc through the same code
// (cartesian_path.hpp).
#include "kr210/motion/lin.hpp"

#include "cartesian_path.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

namespace kr210::motion {

namespace detail {

std::string format(const char* fmt, double a, double b, double c, double d, double e) {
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

}  // namespace detail

namespace {

using detail::CartesianPath;
using detail::format;
using detail::refuse;

/// Path parameter u in [0, 1]: position along the line and slerp fraction.
struct LinePath final : CartesianPath {
  Eigen::Vector3d p0;
  Eigen::Vector3d p1;
  Eigen::Quaterniond r0;
  Eigen::Quaterniond r1;
  Pose at(double u) const override {
    Pose pose = Pose::Identity();
    pose.linear() = r0.slerp(u, r1).toRotationMatrix();
    pose.translation() = p0 + u * (p1 - p0);
    return pose;
  }
};

/// The gripper_link pose (what the IK solves) of the TCP path.
struct GripperPath {
  const CartesianPath& tcp;
  Pose gripper_in_tcp;  ///< the inverse of the tool's TCP in gripper_link
  Pose at(double u) const { return tcp.at(u) * gripper_in_tcp; }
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

/// Wrist threshold of the IK while a line leaves the wrist singularity [rad].
constexpr double kFineWristSingularityRad = 1e-9;

/// `leaving_singular`: the line starts at a singularity; samples below the manipulability bound
/// are accepted while the manipulability does not fall (the wrist is leaving it), until it first
/// reaches the bound. The joint velocity and acceleration checks still apply to them.
Pass sample_path(const RobotModel& model, const JointVector& start_q, const GripperPath& path,
                 const AxisProfile& profile, double period_s, const LinLimits& ll,
                 bool leaving_singular) {
  Pass pass;
  bool leaving = leaving_singular;
  double w_prev = leaving ? kinematics::manipulability(model, start_q) : 0.0;
  const double T = profile.duration_s();
  const auto n = static_cast<std::size_t>(std::ceil(T / period_s - 1e-9));
  pass.table.resize(n + 1);
  pass.table[0].q = start_q;
  kinematics::IkResult ik;
  const kinematics::InverseKinematics solver(model);  // one per pass: the model's part done once
  // While leaving the wrist singularity, q5 and q4 follow the geometry however small q5 is (the
  // model's IK holds q4 at the seed and sets q5 = 0 below its threshold, a step when it ends).
  RobotModel fine = model;
  fine.wrist_singularity_rad = kFineWristSingularityRad;
  const kinematics::InverseKinematics fine_solver(fine);
  const JointLimits& lim = model.limits;
  for (std::size_t k = 1; k <= n; ++k) {
    const double u = profile.sample(static_cast<double>(k) * period_s).p;
    const Pose tcp = path.tcp.at(u);
    const Pose pose = tcp * path.gripper_in_tcp;
    const JointVector& seed = pass.table[k - 1].q;
    const kinematics::IkStatus status = (leaving ? fine_solver : solver).solve(pose, seed, ik);
    const Eigen::Vector3d x = tcp.translation();
    const std::string at = format("path point at %.1f %% of the ", 100.0 * u) + path.tcp.noun +
                           format(" (%.3f, %.3f, %.3f) m", x.x(), x.y(), x.z());
    if (status != kinematics::IkStatus::ok || ik.count == 0) {
      pass.status = PlanStatus::unreachable;
      pass.reason = at + " is out of reach";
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
      pass.reason = at + format(" needs a joint beyond its limits (joint %.0f)", joint + 1.0);
      pass.fail_fraction = u;
      return pass;
    }
    const kinematics::IkSolution& sol = ik.solutions[*best];
    const double w = kinematics::manipulability(model, sol.q);
    if (leaving) {
      if (w >= ll.min_manipulability) {
        leaving = false;
      } else if (w >= w_prev * (1.0 - 1e-9)) {
        w_prev = w;
      } else {
        leaving = false;  // turned back towards the singularity: judged as any other sample
      }
    }
    if ((sol.singular || w < ll.min_manipulability) && !leaving) {
      pass.status = PlanStatus::singular;
      const double w_start = kinematics::manipulability(model, start_q);
      if (w_start < ll.min_manipulability) {
        // The start itself is singular (all-zero joints: joint 5 at 0 aligns joints 4 and 6): say
        // what to change rather than where.
        pass.reason =
            "the " + path.tcp.noun +
            format(
                " starts at a singularity (manipulability %.2e at the start joints, joint 5 = "
                "%.3f rad): move joint 5 away from 0 first (e.g. plan ptp to the start joints "
                "with joint 5 = 0.5 rad, or --from with such joints), then plan from there",
                w_start, start_q[4]);
      } else {
        pass.reason =
            at + format(
                     " is at a singularity (manipulability %.2e): choose a target or a start "
                     "whose path keeps joint 5 away from 0 and the wrist away from the axis "
                     "of joint 1, or move there with plan ptp",
                     w);
      }
      pass.fail_fraction = u;
      return pass;
    }
    const JointVector step = sol.q - seed;
    int joint = 0;
    const double jump = step.cwiseAbs().maxCoeff(&joint);
    if (jump > ll.max_joint_step_rad) {
      pass.status = PlanStatus::joint_jump;
      pass.reason = format("joint %.0f would jump by %.3f rad between samples at %.1f %% of the ",
                           joint + 1.0, jump, 100.0 * u) +
                    path.tcp.noun + " (IK branch change near a singularity)";
      pass.fail_fraction = u;
      return pass;
    }
    pass.table[k].q = sol.q;
  }
  if (leaving && n > 0) {
    pass.status = PlanStatus::singular;
    pass.reason = "the " + path.tcp.noun +
                  " starts at the wrist singularity (joint 5 = 0) and never leaves it: choose a "
                  "target orientation that tilts the gripper, or move joint 5 away from 0 first "
                  "(plan ptp)";
    pass.fail_fraction = 1.0;
    return pass;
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

/// At the wrist singularity: the joints with which the line leaves it (q4 from the IK of the
/// line's first steps, q6 turned against it so that the gripper pose stays), or nothing when the
/// line does not tilt the wrist or the turn leaves the joint limits.
std::optional<JointVector> wrist_departure(const RobotModel& model, const JointVector& start_q,
                                           const Pose& start_pose, const GripperPath& path) {
  RobotModel fine = model;
  fine.wrist_singularity_rad = kFineWristSingularityRad;
  const kinematics::InverseKinematics solver(fine);
  kinematics::IkResult ik;
  const JointLimits& lim = model.limits;
  // The IK solution at u nearest to the start in the arm joints and q5 (q4 and q6 are free at
  // the singularity), if it is off the singularity.
  auto off_singular = [&](double u) -> std::optional<JointVector> {
    if (solver.solve(path.at(u), start_q, ik) != kinematics::IkStatus::ok) {
      return std::nullopt;
    }
    int best = -1;
    double best_d = 1e300;
    for (int c = 0; c < ik.count; ++c) {
      const kinematics::IkSolution& sol = ik.solutions[c];
      if (!sol.within_limits) {
        continue;
      }
      const double d = (sol.q.head<3>() - start_q.head<3>()).norm() + std::fabs(sol.q[4]);
      if (d < best_d) {
        best_d = d;
        best = c;
      }
    }
    if (best < 0 || ik.solutions[best].singular) {
      return std::nullopt;
    }
    return ik.solutions[best].q;
  };
  double u_lo = 0.0;
  std::optional<JointVector> hit;
  double u_hi = 0.0;
  for (const double u : {1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0}) {
    hit = off_singular(u);
    if (hit) {
      u_hi = u;
      break;
    }
    u_lo = u;
  }
  if (!hit) {
    return std::nullopt;
  }
  // Where the IK first leaves the singularity (below, it holds q4 at the seed): q4 from there
  // continues without a step.
  for (int i = 0; i < 20; ++i) {
    const double mid = 0.5 * (u_lo + u_hi);
    const std::optional<JointVector> q = off_singular(mid);
    if (q) {
      u_hi = mid;
      hit = q;
    } else {
      u_lo = mid;
    }
  }
  // q4 from the IK is one of its 2 pi copies (joint 4 spans +-350 deg; the IK's copies tie in
  // the arm joints and q5): the one nearest the start's q4 within the limits, so that the turn
  // at the start is the short way round.
  double q4 = (*hit)[3];
  for (const double wrap : {2.0 * M_PI, -2.0 * M_PI}) {
    const double c = (*hit)[3] + wrap;
    if (c >= lim.lower_rad[3] && c <= lim.upper_rad[3] &&
        std::fabs(c - start_q[3]) < std::fabs(q4 - start_q[3])) {
      q4 = c;
    }
  }
  // q4 + q6 fixes the pose at q5 = 0 (checked by FK below); try the 2 pi copies of q6.
  std::optional<JointVector> found;
  for (const double wrap : {0.0, 2.0 * M_PI, -2.0 * M_PI}) {
    JointVector q = start_q;
    q[3] = q4;
    q[5] = start_q[5] + (start_q[3] - q4) + wrap;
    if (q[5] < lim.lower_rad[5] || q[5] > lim.upper_rad[5]) {
      continue;
    }
    const Pose p = kinematics::forward(model, q);
    if ((p.translation() - start_pose.translation()).norm() > 1e-9 ||
        (p.linear() - start_pose.linear()).norm() > 1e-9) {
      continue;
    }
    if (!found || std::fabs(q[5] - start_q[5]) < std::fabs((*found)[5] - start_q[5])) {
      found = q;
    }
  }
  return found;
}

}  // namespace

namespace detail {

std::optional<LinPlan> check_cartesian_inputs(const RobotModel& model, const JointVector& start_q,
                                              const Pose& target, double speed_fraction,
                                              double period_s) {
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
  return std::nullopt;
}

LinPlan plan_cartesian(const RobotModel& model, const JointVector& start_q,
                       const CartesianPath& tcp_path, const Pose& tcp_in_gripper,
                       double speed_fraction, double period_s, const LinLimits& ll) {
  const JointLimits& lim = model.limits;
  const GripperPath path{tcp_path, tcp_in_gripper.inverse(Eigen::Isometry)};
  const Pose start_pose = kinematics::forward(model, start_q);
  const double length_m = tcp_path.length_m;
  const double angle_rad = tcp_path.angle_rad;
  LinPlan plan;
  if (length_m < 1e-9 && angle_rad < 1e-9) {
    plan.status = PlanStatus::ok;
    plan.speed_fraction_used = speed_fraction;
    plan.trajectory.set_rest(start_q);
    return plan;
  }
  // A start at the wrist singularity (q5 = 0: joints 4 and 6 aligned, only q4 + q6 fixed by the
  // pose): the line leaves it only with the q5 axis across the direction the gripper tilts, so
  // take q4 from the line's first steps (as the IK seeds do) and turn joints 4 and 6 there first,
  // against each other, with the gripper standing still.
  const bool singular_start = kinematics::manipulability(model, start_q) < ll.min_manipulability;
  JointVector line_start = start_q;
  // The turn: q4 = q4_0 + s(t), q6 = q6_0 - s(t) with one profile s (the sum, and so the
  // pose, stays), within the tighter limits of the two joints.
  AxisProfile turn;
  double turn_q6 = 0.0;  // q6 distance of the turn (q4's is turn.end().p)
  if (singular_start && std::fabs(start_q[4]) <= model.wrist_singularity_rad) {
    const std::optional<JointVector> aligned = wrist_departure(model, start_q, start_pose, path);
    if (aligned && (*aligned - start_q).cwiseAbs().maxCoeff() > 1e-9) {
      // q6 may turn further than q4 (a 2 pi copy): the limits of s are those of the faster one.
      const double d4 = (*aligned)[3] - start_q[3];
      const double r =
          std::max(1.0, std::fabs((*aligned)[5] - start_q[5]) / std::max(std::fabs(d4), 1e-12));
      const double sf = speed_fraction;
      const AxisLimits tl{
          std::min(lim.velocity_rad_s[3], lim.velocity_rad_s[5]) * sf / r,
          std::min(lim.acceleration_rad_s2[3], lim.acceleration_rad_s2[5]) * sf * sf / r,
          std::min(lim.jerk_rad_s3[3], lim.jerk_rad_s3[5]) * sf * sf * sf / r};
      if (plan_axis_fastest(tl, {0.0, 0.0, 0.0}, d4, turn) != ScurveStatus::ok) {
        return refuse(PlanStatus::invalid_input, "joint limits of joints 4 and 6 must be positive",
                      0.0);
      }
      turn_q6 = (*aligned)[5] - start_q[5];
      line_start = *aligned;
    }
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
    Pass pass = sample_path(model, line_start, path, profile, period_s, ll, singular_start);
    if (pass.status != PlanStatus::ok) {
      return refuse(pass.status, std::move(pass.reason), pass.fail_fraction);
    }
    if (pass.velocity_ratio <= 1.0 && pass.acceleration_ratio <= 1.0) {
      plan.status = PlanStatus::ok;
      plan.speed_reduced = s < speed_fraction;
      plan.speed_fraction_used = s;
      if (turn.duration_s() > 0.0) {
        // The wrist turn first, sampled at the same period, then the line.
        const auto n_align = static_cast<std::size_t>(std::ceil(turn.duration_s() / period_s));
        std::vector<JointState> table(n_align + pass.table.size());
        const double d4 = turn.end().p;
        for (std::size_t k = 0; k < n_align; ++k) {
          const AxisState a = turn.sample(static_cast<double>(k) * period_s);
          JointState& t = table[k];
          t.q = start_q;
          t.q[3] += a.p;
          t.q[5] += a.p * turn_q6 / d4;
          t.qd[3] = a.v;
          t.qd[5] = a.v * turn_q6 / d4;
          t.qdd[3] = a.a;
          t.qdd[5] = a.a * turn_q6 / d4;
        }
        std::copy(pass.table.begin(), pass.table.end(), table.begin() + n_align);
        pass.table = std::move(table);
      }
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

}  // namespace detail

LinPlan plan_lin(const RobotModel& model, const JointVector& start_q, const Pose& target,
                 double speed_fraction, double period_s) {
  return plan_lin(model, start_q, target, speed_fraction, period_s, LinLimits{});
}

LinPlan plan_lin(const RobotModel& model, const JointVector& start_q, const Pose& target,
                 double speed_fraction, double period_s, const LinLimits& ll) {
  return plan_lin(model, start_q, target, speed_fraction, period_s, ll, Pose::Identity());
}

LinPlan plan_lin(const RobotModel& model, const JointVector& start_q, const Pose& target,
                 double speed_fraction, double period_s, const LinLimits& ll,
                 const Pose& tcp_in_gripper) {
  if (auto refusal =
          detail::check_cartesian_inputs(model, start_q, target, speed_fraction, period_s)) {
    return std::move(*refusal);
  }
  if (!tcp_in_gripper.matrix().allFinite()) {
    return refuse(PlanStatus::invalid_input, "the tool frame is not finite", 0.0);
  }
  const Pose start_tcp = kinematics::forward(model, start_q) * tcp_in_gripper;
  LinePath path;
  path.noun = "line";
  path.p0 = start_tcp.translation();
  path.p1 = target.translation();
  path.r0 = Eigen::Quaterniond(start_tcp.rotation()).normalized();
  path.r1 = Eigen::Quaterniond(target.rotation()).normalized();
  if (path.r0.dot(path.r1) < 0.0) {
    path.r1.coeffs() = -path.r1.coeffs();  // the short way round
  }
  path.length_m = (path.p1 - path.p0).norm();
  path.angle_rad = path.r0.angularDistance(path.r1);
  return detail::plan_cartesian(model, start_q, path, tcp_in_gripper, speed_fraction, period_s, ll);
}

}  // namespace kr210::motion
