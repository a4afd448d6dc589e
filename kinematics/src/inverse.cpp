// Closed-form inverse kinematics of the KR210 by wrist-centre decoupling.
//
// Position: the wrist centre fixes q1 (shoulder front or back), then q2 and q3 (elbow up or down)
// from the triangle upper arm / forearm in the arm plane. Orientation: R36 = R03^T R06 is a
// Z-Y-Z rotation of the spherical wrist, two branches (wrist flip). Every length comes from the
// OPW parameters derived from the DH table; nothing about the KR210 is typed in here.
#include "kr210/kinematics/kinematics.hpp"
#include "trig.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kr210::kinematics {
namespace {

// Rotations must be orthonormal to this (max |R^T R - I| entry) and right-handed.
constexpr double kOrthonormalTolerance = 1e-6;
// |cos| of the elbow triangle may exceed 1 by rounding this much and still count as the boundary.
constexpr double kReachTolerance = 1e-12;
// Joint values this close outside a limit are rounding, not a violation; they are clamped.
constexpr double kLimitTolerance = 1e-12;

[[nodiscard]] bool finite_pose(const Pose& pose) noexcept {
  return pose.matrix().topRows<3>().allFinite();
}

[[nodiscard]] bool orthonormal(const Eigen::Matrix3d& r) noexcept {
  const Eigen::Matrix3d error = r.transpose() * r - Eigen::Matrix3d::Identity();
  return error.cwiseAbs().maxCoeff() <= kOrthonormalTolerance && r.determinant() > 0.0;
}

// Wraps to [-pi, pi]. Inputs are sums of a few atan2 results and offsets, so the rounding to
// the nearest whole turn fits an int; the cast is one instruction (std::remainder and
// std::nearbyint are library calls).
[[nodiscard]] double wrap(double angle) noexcept {
  constexpr double kTwoPi = 2.0 * kPi;
  constexpr double kTurnsPerRad = 1.0 / kTwoPi;
  const double turns = angle * kTurnsPerRad;
  return angle - kTwoPi * static_cast<double>(static_cast<int>(turns + std::copysign(0.5, turns)));
}

// The in-limit values among q - 2pi, q, q + 2pi (clamped by at most kLimitTolerance). The limit
// tests are branch-free: on random poses their outcome is a coin toss, and mispredicted branches
// were a third of the cost of the IK.
struct Candidates {
  double value[3];
  int count;
  double wrapped;
};

[[nodiscard]] Candidates candidates(double q, double lower, double upper) noexcept {
  Candidates c;
  c.wrapped = wrap(q);
  c.count = 0;
  for (const double v : {c.wrapped - 2.0 * kPi, c.wrapped, c.wrapped + 2.0 * kPi}) {
    const bool in = (v >= lower - kLimitTolerance) & (v <= upper + kLimitTolerance);
    c.value[c.count] = std::min(std::max(v, lower), upper);
    c.count += in ? 1 : 0;
  }
  return c;
}

[[nodiscard]] Candidates candidates(const RobotModel& model, int joint, double q) noexcept {
  return candidates(q, model.limits.lower_rad[joint], model.limits.upper_rad[joint]);
}

// Pushes every combination of the joints' in-limit values, or, when some joint has none, the
// wrapped values flagged out of limits.
void emit(const Candidates (&c)[kNumJoints], bool singular, IkResult& out) noexcept {
  bool within = true;
  for (int i = 0; i < kNumJoints; ++i) {
    within = within & (c[i].count > 0);
  }
  if (!within) {
    if (out.count >= kMaxIkSolutions) {
      out.truncated = true;
      return;
    }
    IkSolution& s = out.solutions[static_cast<std::size_t>(out.count++)];
    for (int i = 0; i < kNumJoints; ++i) {
      s.q[i] = c[i].count > 0 ? c[i].value[0] : c[i].wrapped;
    }
    s.within_limits = false;
    s.singular = singular;
    return;
  }
  int index[kNumJoints] = {};
  while (true) {
    if (out.count >= kMaxIkSolutions) {
      out.truncated = true;
      return;
    }
    IkSolution& s = out.solutions[static_cast<std::size_t>(out.count++)];
    for (int i = 0; i < kNumJoints; ++i) {
      s.q[i] = c[i].value[index[i]];
    }
    s.within_limits = true;
    s.singular = singular;
    // Next combination (odometer over the joints).
    int i = kNumJoints - 1;
    for (; i >= 0; --i) {
      if (++index[i] < c[i].count) {
        break;
      }
      index[i] = 0;
    }
    if (i < 0) {
      return;
    }
  }
}

}  // namespace

IkStatus inverse(const RobotModel& model, const Pose& target, const JointVector& seed,
                 IkResult& out) noexcept {
  out.count = 0;
  out.truncated = false;
  out.status = IkStatus::invalid_input;
  const std::optional<OpwParameters> opw = opw_parameters(model);
  if (!opw || !finite_pose(target) || !seed.allFinite() || !orthonormal(target.linear())) {
    return out.status;
  }
  const OpwParameters& p = *opw;
  const auto& rows = model.joints;

  // Gripper pose in DH terms, then the wrist centre: origin of frame 6 (= frames 4 and 5).
  const Eigen::Matrix3d r_dh = target.linear() * model.dh_to_urdf.transpose();
  const Pose tool = dh_transform(model.tool, 0.0);
  const Eigen::Matrix3d r06 = r_dh * tool.linear().transpose();
  const Eigen::Vector3d wc = target.translation() - r06 * tool.translation();

  // Arm plane: wc = Rz(theta1) * (r, b, .) with r = +-sqrt(x^2 + y^2 - b^2).
  const double rho2 = wc.x() * wc.x() + wc.y() * wc.y();
  const double r2 = rho2 - p.b_m * p.b_m;
  if (r2 < -kReachTolerance) {
    out.status = IkStatus::unreachable;
    return out.status;
  }
  const double r = std::sqrt(std::max(r2, 0.0));
  const bool shoulder_singular = r < model.shoulder_singularity_m;

  // Elbow triangle: upper arm c2, forearm k = |(a2, c3)| at angle phi in frame 3.
  const double k = std::sqrt(p.a2_m * p.a2_m + p.c3_m * p.c3_m);
  const double phi = std::atan2(p.c3_m, -p.a2_m);
  const double cos_phi = -p.a2_m / k;
  const double sin_phi = p.c3_m / k;
  const double height = p.c1_m - wc.z();
  const double azimuth = std::atan2(wc.y(), wc.x());

  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    double radial = shoulder == 0 ? r : -r;
    double theta1 =
        azimuth - (p.b_m == 0.0 ? (shoulder == 0 ? 0.0 : kPi) : std::atan2(p.b_m, radial));
    const auto elbow_cos = [&](double in_plane) {
      const double reach = in_plane - p.a1_m;
      return (reach * reach + height * height - p.c2_m * p.c2_m - k * k) / (2.0 * p.c2_m * k);
    };
    double d = elbow_cos(radial);
    if (shoulder_singular) {
      // q1 is free: keep the seed's and project the wrist centre into that arm plane, unless the
      // projection falls outside the reach (a stretched arm near the axis): then the exact q1.
      const double seed_theta1 = seed[0] + rows[0].theta_offset_rad + (shoulder == 0 ? 0.0 : kPi);
      const auto [s1, c1] = detail::sincos_exact(seed_theta1);
      const double projected = wc.x() * c1 + wc.y() * s1;
      const double d_projected = elbow_cos(projected);
      if (std::abs(d_projected) <= 1.0 + kReachTolerance) {
        theta1 = seed_theta1;
        radial = projected;
        d = d_projected;
      }
    }
    if (std::abs(d) > 1.0 + kReachTolerance) {
      continue;
    }
    const double reach = radial - p.a1_m;
    const double cos_elbow = std::clamp(d, -1.0, 1.0);
    const double sin_elbow = std::sqrt(1.0 - cos_elbow * cos_elbow);
    // Elbow angle in [0, pi]: 0 is stretched (outer boundary), pi folded (inner boundary).
    const double elbow_abs = std::atan2(sin_elbow, cos_elbow);
    const bool elbow_singular =
        elbow_abs <= model.elbow_singularity_rad || kPi - elbow_abs <= model.elbow_singularity_rad;
    const int elbows = sin_elbow > 0.0 ? 2 : 1;
    const detail::SinCos sc1 = detail::sincos_exact(theta1);
    for (int elbow = 0; elbow < elbows; ++elbow) {
      const double sin_e = elbow == 0 ? sin_elbow : -sin_elbow;
      // theta3 = elbow angle - phi; its sine and cosine by the difference formulas.
      const double theta3 = (elbow == 0 ? elbow_abs : -elbow_abs) - phi;
      const detail::SinCos sc3{sin_e * cos_phi - cos_elbow * sin_phi,
                               cos_elbow * cos_phi + sin_e * sin_phi};
      // theta2 = atan2(height, reach) - atan2(w, u) for the elbow's (u, w) in frame 2, as one
      // atan2 of the difference.
      const double u = p.c2_m + k * cos_elbow;
      const double w = k * sin_e;
      const double y2 = height * u - reach * w;
      const double x2 = reach * u + height * w;
      const double n2 = std::sqrt(x2 * x2 + y2 * y2);
      if (!(n2 > 0.0)) {
        continue;  // wrist centre on the joint_2 axis: only possible if c2 = k
      }
      const double theta2 = std::atan2(y2, x2);
      const detail::SinCos sc2{y2 / n2, x2 / n2};

      JointVector q;
      q[0] = theta1 - rows[0].theta_offset_rad;
      q[1] = theta2 - rows[1].theta_offset_rad;
      q[2] = theta3 - rows[2].theta_offset_rad;
      Pose t03 = Pose::Identity();
      detail::apply_dh(t03, rows[0], sc1);
      detail::apply_dh(t03, rows[1], sc2);
      detail::apply_dh(t03, rows[2], sc3);
      const Eigen::Matrix3d r36 = t03.linear().transpose() * r06;
      // q1..q3 are shared by both wrist solutions: their candidates once.
      Candidates c[kNumJoints];
      for (int i = 0; i < 3; ++i) {
        c[i] = candidates(model, i, q[i]);
      }
      // R36 = Rx(-pi/2) Rz(t4) Rx(pi/2) Rz(t5) Rx(-pi/2) Rz(t6) = Rx(-pi/2) Rz(t4) Ry(-t5) Rz(t6),
      // so m = Rx(pi/2) R36 is Z-Y-Z with the middle angle beta = -t5.
      Eigen::Matrix3d m;
      m.row(0) = r36.row(0);
      m.row(1) = -r36.row(2);
      m.row(2) = r36.row(1);
      const double sin_beta = std::sqrt(m(0, 2) * m(0, 2) + m(1, 2) * m(1, 2));
      const double beta = std::atan2(sin_beta, m(2, 2));  // [0, pi]
      const bool wrist_singular = beta < model.wrist_singularity_rad;
      const bool singular = shoulder_singular || elbow_singular || wrist_singular ||
                            kPi - beta < model.wrist_singularity_rad;
      if (wrist_singular) {
        // q5 = 0: only theta4 + theta6 is defined. Keep q4 at the seed, the rest goes to q6.
        const double sum = std::atan2(m(1, 0) - m(0, 1), m(0, 0) + m(1, 1));
        const double theta4 = seed[3] + rows[3].theta_offset_rad;
        q[3] = seed[3];
        q[4] = 0.0 - rows[4].theta_offset_rad;  // +0, never -0
        q[5] = sum - theta4 - rows[5].theta_offset_rad;
        for (int i = 3; i < kNumJoints; ++i) {
          c[i] = candidates(model, i, q[i]);
        }
        emit(c, singular, out);
        continue;
      }
      const double theta4 = std::atan2(m(1, 2), m(0, 2));
      const double theta6 = std::atan2(m(2, 1), -m(2, 0));
      for (int flip = 0; flip < 2; ++flip) {
        const double t4 = flip == 0 ? theta4 : theta4 + kPi;
        const double t5 = flip == 0 ? -beta : beta;
        const double t6 = flip == 0 ? theta6 : theta6 + kPi;
        q[3] = t4 - rows[3].theta_offset_rad;
        q[4] = t5 - rows[4].theta_offset_rad;
        q[5] = t6 - rows[5].theta_offset_rad;
        for (int i = 3; i < kNumJoints; ++i) {
          c[i] = candidates(model, i, q[i]);
        }
        emit(c, singular, out);
      }
    }
  }
  out.status = out.count > 0 ? IkStatus::ok : IkStatus::unreachable;
  return out.status;
}

std::optional<int> select_nearest(const RobotModel& model, const IkResult& result,
                                  const JointVector& seed) noexcept {
  if (result.status != IkStatus::ok || !seed.allFinite()) {
    return std::nullopt;
  }
  std::optional<int> best;
  double best_distance = std::numeric_limits<double>::infinity();
  for (int i = 0; i < result.count && i < kMaxIkSolutions; ++i) {
    const IkSolution& s = result.solutions[static_cast<std::size_t>(i)];
    if (!s.within_limits) {
      continue;
    }
    const double distance = (s.q - seed).cwiseAbs2().cwiseProduct(model.selection_weights).sum();
    if (distance < best_distance) {
      best_distance = distance;
      best = i;
    }
  }
  return best;
}

}  // namespace kr210::kinematics
