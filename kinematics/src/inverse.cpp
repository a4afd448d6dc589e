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

// The in-limit values among q - 2pi, q, q + 2pi (clamped by at most kLimitTolerance).
struct Candidates {
  double value[3];
  int count;
  double wrapped;
};

// One joint's limits as the candidate search uses them, set up once per call.
struct JointRange {
  double lower;
  double upper;
  double low;   // lower - kLimitTolerance
  double high;  // upper + kLimitTolerance
  bool below;   // q - 2pi can be in limits (lower < -pi): joints 1, 4, 6 of the KR210
  bool above;   // q + 2pi can be in limits (upper > pi)
};

void joint_ranges(const RobotModel& model, JointRange (&out)[kNumJoints]) noexcept {
  for (int i = 0; i < kNumJoints; ++i) {
    JointRange& r = out[i];
    r.lower = model.limits.lower_rad[i];
    r.upper = model.limits.upper_rad[i];
    r.low = r.lower - kLimitTolerance;
    r.high = r.upper + kLimitTolerance;
    r.below = r.low < -kPi;
    r.above = r.high > kPi;
  }
}

// The in-limit values among q - 2pi, q, q + 2pi, in that order, clamped by at most
// kLimitTolerance. The limit tests are branch-free (on random poses their outcome is a coin
// toss, and mispredicted branches were a third of the cost of the IK); the tests of `below` and
// `above` are the same on every call for a joint, so they predict.
void candidates(double q, const JointRange& r, Candidates& c) noexcept {
  constexpr double kTwoPi = 2.0 * kPi;
  constexpr double kTurnsPerRad = 1.0 / kTwoPi;
  constexpr double kRoundShift = 0x1.8p52;
  // Wrapped to [-pi, pi]: minus the nearest whole number of turns, rounded by adding and
  // subtracting 1.5 * 2^52 (two instructions; std::remainder is a library call).
  const double turns = (q * kTurnsPerRad + kRoundShift) - kRoundShift;
  const double wrapped = q - kTwoPi * turns;
  c.wrapped = wrapped;
  const auto in = [&r](double v) { return static_cast<int>((v >= r.low) & (v <= r.high)); };
  const auto clamp = [&r](double v) { return std::min(std::max(v, r.lower), r.upper); };
  int n = 0;
  if (r.below) {
    c.value[n] = clamp(wrapped - kTwoPi);
    n += in(wrapped - kTwoPi);
  }
  c.value[n] = clamp(wrapped);
  n += in(wrapped);
  if (r.above) {
    c.value[n] = clamp(wrapped + kTwoPi);
    n += in(wrapped + kTwoPi);
  }
  c.count = n;
}

// The candidates of the three joints first .. first + 2 for the values q[first ..].
void candidates(const JointVector& q, int first, const JointRange (&ranges)[kNumJoints],
                Candidates (&c)[kNumJoints]) noexcept {
  for (int i = first; i < first + 3; ++i) {
    candidates(q[i], ranges[i], c[i]);
  }
}

// Pushes every combination of the joints' in-limit values, or, when some joint has none, the
// wrapped values flagged out of limits.
void emit(const Candidates (&c)[kNumJoints], bool singular, IkResult& out) noexcept {
  const bool within =
      c[0].count * c[1].count * c[2].count * c[3].count * c[4].count * c[5].count > 0;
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
  // One loop per joint, innermost last: the order of an odometer over the joints.
  for (int i0 = 0; i0 < c[0].count; ++i0) {
    for (int i1 = 0; i1 < c[1].count; ++i1) {
      for (int i2 = 0; i2 < c[2].count; ++i2) {
        for (int i3 = 0; i3 < c[3].count; ++i3) {
          for (int i4 = 0; i4 < c[4].count; ++i4) {
            for (int i5 = 0; i5 < c[5].count; ++i5) {
              if (out.count >= kMaxIkSolutions) {
                out.truncated = true;
                return;
              }
              IkSolution& s = out.solutions[static_cast<std::size_t>(out.count++)];
              s.q[0] = c[0].value[i0];
              s.q[1] = c[1].value[i1];
              s.q[2] = c[2].value[i2];
              s.q[3] = c[3].value[i3];
              s.q[4] = c[4].value[i4];
              s.q[5] = c[5].value[i5];
              s.within_limits = true;
              s.singular = singular;
            }
          }
        }
      }
    }
  }
}

}  // namespace

KR210_KINEMATICS_HOT IkStatus inverse(const RobotModel& model, const Pose& target,
                                      const JointVector& seed, IkResult& out) noexcept {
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
  // The tool row of an OPW table is Rz(theta_offset) Tz(c4) (alpha = a = 0, checked above): its
  // origin lies on z of frame 6, and without an offset frame 6 has the gripper's rotation.
  Eigen::Matrix3d r06 = r_dh;
  if (model.tool.theta_offset_rad != 0.0) {
    const auto [s, c] = detail::sincos_exact(model.tool.theta_offset_rad);
    Eigen::Matrix3d rz_transposed;
    // clang-format off
    rz_transposed << c,   s,   0.0,
                     -s,  c,   0.0,
                     0.0, 0.0, 1.0;
    // clang-format on
    r06 = r_dh * rz_transposed;
  }
  const Eigen::Vector3d wc = target.translation() - p.c4_m * r06.col(2);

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
  // phi and the azimuth of the wrist centre in one pass.
  detail::Lanes phi_azimuth;
  detail::atan2_lanes(detail::Lanes{p.c3_m, wc.y()}, detail::Lanes{-p.a2_m, wc.x()}, phi_azimuth);
  const double phi = phi_azimuth[0];
  const double cos_phi = -p.a2_m / k;
  const double sin_phi = p.c3_m / k;
  const double height = p.c1_m - wc.z();
  const double azimuth = phi_azimuth[1];
  JointRange ranges[kNumJoints];
  joint_ranges(model, ranges);

  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    double radial = shoulder == 0 ? r : -r;
    double theta1 =
        azimuth - (p.b_m == 0.0 ? (shoulder == 0 ? 0.0 : kPi) : detail::atan2_fast(p.b_m, radial));
    const auto elbow_cos = [&](double in_plane) {
      const double reach = in_plane - p.a1_m;
      return (reach * reach + height * height - p.c2_m * p.c2_m - k * k) / (2.0 * p.c2_m * k);
    };
    double d = elbow_cos(radial);
    bool theta1_from_seed = false;
    if (shoulder_singular) {
      // q1 is free: keep the seed's and project the wrist centre into that arm plane, unless the
      // projection falls outside the reach (a stretched arm near the axis): then the exact q1.
      const double seed_theta1 = seed[0] + rows[0].theta_offset_rad + (shoulder == 0 ? 0.0 : kPi);
      const auto [s1, c1] = detail::sincos_exact(seed_theta1);
      const double projected = wc.x() * c1 + wc.y() * s1;
      const double d_projected = elbow_cos(projected);
      if (std::abs(d_projected) <= 1.0 + kReachTolerance) {
        theta1 = seed_theta1;
        theta1_from_seed = true;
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
    const double elbow_abs = detail::atan2_fast(sin_elbow, cos_elbow);
    const bool elbow_singular =
        elbow_abs <= model.elbow_singularity_rad || kPi - elbow_abs <= model.elbow_singularity_rad;
    const int elbows = sin_elbow > 0.0 ? 2 : 1;
    // sin and cos of theta1 = azimuth - atan2(b, radial) by the difference formula, from the
    // wrist centre itself (rho^2 = radial^2 + b^2): no trig, and no libm call.
    const detail::SinCos sc1 = theta1_from_seed || !(rho2 > 0.0)
                                   ? detail::sincos_exact(theta1)
                                   : detail::SinCos{(wc.y() * radial - wc.x() * p.b_m) / rho2,
                                                    (wc.x() * radial + wc.y() * p.b_m) / rho2};
    // theta2 = atan2(height, reach) - atan2(w, u) for the elbow's (u, w) in frame 2, as one
    // atan2 of the difference; for both elbows in one pass.
    const double u = p.c2_m + k * cos_elbow;
    const double w_up = k * sin_elbow;
    const detail::Lanes y2{height * u - reach * w_up, height * u + reach * w_up};
    const detail::Lanes x2{reach * u + height * w_up, reach * u - height * w_up};
    detail::Lanes theta2_of;
    detail::atan2_lanes(y2, x2, theta2_of);
    for (int elbow = 0; elbow < elbows; ++elbow) {
      const double sin_e = elbow == 0 ? sin_elbow : -sin_elbow;
      // theta3 = elbow angle - phi; its sine and cosine by the difference formulas.
      const double theta3 = (elbow == 0 ? elbow_abs : -elbow_abs) - phi;
      const detail::SinCos sc3{sin_e * cos_phi - cos_elbow * sin_phi,
                               cos_elbow * cos_phi + sin_e * sin_phi};
      const double n2 = std::sqrt(x2[elbow] * x2[elbow] + y2[elbow] * y2[elbow]);
      if (!(n2 > 0.0)) {
        continue;  // wrist centre on the joint_2 axis: only possible if c2 = k
      }
      const double theta2 = theta2_of[elbow];
      const detail::SinCos sc2{y2[elbow] / n2, x2[elbow] / n2};

      JointVector q;
      q[0] = theta1 - rows[0].theta_offset_rad;
      q[1] = theta2 - rows[1].theta_offset_rad;
      q[2] = theta3 - rows[2].theta_offset_rad;
      // R03 = Rz(theta1) Rx(-pi/2) Rz(theta2 + theta3), the twists of the OPW structure that
      // opw_parameters checked; theta2 + theta3 by the sum formulas.
      const double s23 = sc2.s * sc3.c + sc2.c * sc3.s;
      const double c23 = sc2.c * sc3.c - sc2.s * sc3.s;
      Eigen::Matrix3d r03;
      // clang-format off
      r03 << sc1.c * c23, -sc1.c * s23, -sc1.s,
             sc1.s * c23, -sc1.s * s23,  sc1.c,
             -s23,        -c23,          0.0;
      // clang-format on
      const Eigen::Matrix3d r36 = r03.transpose() * r06;
      // q1..q3 are shared by both wrist solutions: their candidates once.
      Candidates c[kNumJoints];
      candidates(q, 0, ranges, c);
      // R36 = Rx(-pi/2) Rz(t4) Rx(pi/2) Rz(t5) Rx(-pi/2) Rz(t6) = Rx(-pi/2) Rz(t4) Ry(-t5) Rz(t6),
      // so m = Rx(pi/2) R36 is Z-Y-Z with the middle angle beta = -t5.
      Eigen::Matrix3d m;
      m.row(0) = r36.row(0);
      m.row(1) = -r36.row(2);
      m.row(2) = r36.row(1);
      const double sin_beta = std::sqrt(m(0, 2) * m(0, 2) + m(1, 2) * m(1, 2));
      // The four angles of the wrist in one pass: beta, theta4, theta6 and, for the singular
      // wrist, theta4 + theta6.
      detail::Lanes beta_theta4;
      detail::Lanes theta6_sum;
      detail::atan2_lanes(detail::Lanes{sin_beta, m(1, 2)}, detail::Lanes{m(2, 2), m(0, 2)},
                          beta_theta4);
      detail::atan2_lanes(detail::Lanes{m(2, 1), m(1, 0) - m(0, 1)},
                          detail::Lanes{-m(2, 0), m(0, 0) + m(1, 1)}, theta6_sum);
      const double beta = beta_theta4[0];  // [0, pi]
      const bool wrist_singular = beta < model.wrist_singularity_rad;
      const bool singular = shoulder_singular || elbow_singular || wrist_singular ||
                            kPi - beta < model.wrist_singularity_rad;
      if (wrist_singular) {
        // q5 = 0: only theta4 + theta6 is defined. Keep q4 at the seed, the rest goes to q6.
        const double sum = theta6_sum[1];
        const double theta4 = seed[3] + rows[3].theta_offset_rad;
        q[3] = seed[3];
        q[4] = 0.0 - rows[4].theta_offset_rad;  // +0, never -0
        q[5] = sum - theta4 - rows[5].theta_offset_rad;
        candidates(q, 3, ranges, c);
        emit(c, singular, out);
        continue;
      }
      const double theta4 = beta_theta4[1];
      const double theta6 = theta6_sum[0];
      for (int flip = 0; flip < 2; ++flip) {
        const double t4 = flip == 0 ? theta4 : theta4 + kPi;
        const double t5 = flip == 0 ? -beta : beta;
        const double t6 = flip == 0 ? theta6 : theta6 + kPi;
        q[3] = t4 - rows[3].theta_offset_rad;
        q[4] = t5 - rows[4].theta_offset_rad;
        q[5] = t6 - rows[5].theta_offset_rad;
        candidates(q, 3, ranges, c);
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
