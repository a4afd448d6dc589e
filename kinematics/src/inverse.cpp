// Closed-form inverse kinematics of the KR210 by wrist-centre decoupling.
//
// Position: the wrist centre fixes q1 (shoulder front or back), then q2 and q3 (elbow up or down)
// from the triangle upper arm / forearm in the arm plane. Orientation: R36 = R03^T R06 is a
// Z-Y-Z rotation of the spherical wrist, two branches (wrist flip). Every length comes from the
// OPW parameters derived from the DH table; nothing about the KR210 is typed in here.
//
// The four arm branches run side by side in the four lanes of a detail::Quad: lane 2 s + e is
// shoulder s (0 front, 1 back) with elbow e (0, 1). A branch that does not exist (its shoulder out
// of reach, the second elbow on the boundary) is computed in its lane, from finite numbers, and
// dropped when the solutions are written.
#include "kr210/kinematics/kinematics.hpp"
#include "trig.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kr210::kinematics {
namespace {

using detail::Quad;
using detail::QuadBits;

// Rotations must be orthonormal to this (max |R^T R - I| entry) and right-handed.
constexpr double kOrthonormalTolerance = 1e-6;
// |cos| of the elbow triangle may exceed 1 by rounding this much and still count as the boundary.
constexpr double kReachTolerance = 1e-12;
// Joint values this close outside a limit are rounding, not a violation; they are clamped.
constexpr double kLimitTolerance = 1e-12;
constexpr double kTwoPi = 2.0 * kPi;

[[nodiscard]] bool finite_pose(const Pose& pose) noexcept {
  return pose.matrix().topRows<3>().allFinite();
}

[[nodiscard]] bool orthonormal(const Eigen::Matrix3d& r) noexcept {
  const Eigen::Matrix3d error = r.transpose() * r - Eigen::Matrix3d::Identity();
  return error.cwiseAbs().maxCoeff() <= kOrthonormalTolerance && r.determinant() > 0.0;
}

// One joint's values in the four lanes, and their in-limit copies.
struct JointCandidates {
  // The in-limit values among q - 2pi, q, q + 2pi, in that order, in the first `count` entries,
  // clamped to the limits by at most kLimitTolerance; with none in limits, value[0] is q wrapped
  // to [-pi, pi].
  Quad value[3];
  Quad count;        // 0 to 3, as doubles
  detail::Int4 n{};  // the same as integers
};

// Lanes of v within [low, high].
template <typename V>
[[gnu::always_inline]] inline detail::Bits<V> inside(const V& v, const V& low,
                                                     const V& high) noexcept {
  return ~(detail::less_mask(v, low) | detail::less_mask(high, v));
}

// Lanes of v clamped to [lower, upper].
template <typename V>
[[gnu::always_inline]] inline V clamp(const V& v, const V& lower, const V& upper) noexcept {
  const V at_least = detail::select(detail::less_mask(v, lower), lower, v);
  return detail::select(detail::less_mask(upper, at_least), upper, at_least);
}

// The candidates of joint values q within [lower, upper], all four lanes at once and without a
// branch on the values (on random poses each limit test is a coin toss). The tests of whether a
// copy can be in limits at all are the same on every call for a joint, so they predict.
void candidates(const Quad& q, double lower, double upper, JointCandidates& c) noexcept {
  constexpr double kTurnsPerRad = 1.0 / kTwoPi;
  constexpr double kRoundShift = 0x1.8p52;
  const double low = lower - kLimitTolerance;
  const double high = upper + kLimitTolerance;
  // Wrapped to [-pi, pi]: minus the nearest whole number of turns, rounded by adding and
  // subtracting 1.5 * 2^52 (std::remainder is a library call).
  const Quad turns = (q * kTurnsPerRad + kRoundShift) - kRoundShift;
  const Quad wrapped = q - kTwoPi * turns;
  const Quad minus = wrapped - kTwoPi;
  const Quad plus = wrapped + kTwoPi;
  const Quad low_q = Quad{} + low;
  const Quad high_q = Quad{} + high;
  const QuadBits in = inside(wrapped, low_q, high_q);
  const QuadBits minus_in = low < -kPi ? inside(minus, low_q, high_q) : QuadBits{};
  const QuadBits plus_in = high > kPi ? inside(plus, low_q, high_q) : QuadBits{};
  const Quad lower_q = Quad{} + lower;
  const Quad upper_q = Quad{} + upper;
  const Quad first = detail::select(minus_in, minus, detail::select(in, wrapped, plus));
  c.value[0] = detail::select(minus_in | in | plus_in, clamp(first, lower_q, upper_q), wrapped);
  c.value[1] = clamp(detail::select(minus_in, wrapped, plus), lower_q, upper_q);
  c.value[2] = clamp(plus, lower_q, upper_q);
  const Quad one = Quad{} + 1.0;
  c.count = detail::select(minus_in, one, Quad{}) + detail::select(in, one, Quad{}) +
            detail::select(plus_in, one, Quad{});
  c.n = __builtin_convertvector(c.count, detail::Int4);
}

// Pushes, for lane `lane`, every combination of the in-limit values of the arm's joints and the
// wrist's or, when some joint has none (`within` false), the wrapped values once, flagged out of
// limits.
void emit(const JointCandidates (&arm)[3], const JointCandidates (&wrist)[3], int lane, bool within,
          bool singular, IkResult& out) noexcept {
  if (!within) {
    if (out.count >= kMaxIkSolutions) {
      out.truncated = true;
      return;
    }
    IkSolution& s = out.solutions[static_cast<std::size_t>(out.count++)];
    for (int i = 0; i < 3; ++i) {
      s.q[i] = arm[i].value[0][lane];
      s.q[3 + i] = wrist[i].value[0][lane];
    }
    s.within_limits = false;
    s.singular = singular;
    return;
  }
  // One loop per joint, innermost last: the order of an odometer over the joints.
  for (int i0 = 0; i0 < arm[0].n[lane]; ++i0) {
    for (int i1 = 0; i1 < arm[1].n[lane]; ++i1) {
      for (int i2 = 0; i2 < arm[2].n[lane]; ++i2) {
        for (int i3 = 0; i3 < wrist[0].n[lane]; ++i3) {
          for (int i4 = 0; i4 < wrist[1].n[lane]; ++i4) {
            for (int i5 = 0; i5 < wrist[2].n[lane]; ++i5) {
              if (out.count >= kMaxIkSolutions) {
                out.truncated = true;
                return;
              }
              IkSolution& s = out.solutions[static_cast<std::size_t>(out.count++)];
              s.q[0] = arm[0].value[i0][lane];
              s.q[1] = arm[1].value[i1][lane];
              s.q[2] = arm[2].value[i2][lane];
              s.q[3] = wrist[0].value[i3][lane];
              s.q[4] = wrist[1].value[i4][lane];
              s.q[5] = wrist[2].value[i5][lane];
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

InverseKinematics::InverseKinematics(const RobotModel& model) noexcept {
  const std::optional<OpwParameters> opw = opw_parameters(model);
  if (!opw) {
    return;
  }
  solvable_ = true;
  opw_ = *opw;
  // R_target = R06 Rz(tool theta) dh_to_urdf (the tool row is Rz(theta) Tz(c4), checked by
  // opw_parameters), so R06 = R_target dh_to_urdf^T Rz(tool theta)^T.
  const auto [s, c] = detail::sincos_exact(model.tool.theta_offset_rad);
  Eigen::Matrix3d rz_transposed;
  // clang-format off
  rz_transposed << c,   s,   0.0,
                   -s,  c,   0.0,
                   0.0, 0.0, 1.0;
  // clang-format on
  target_to_frame6_ = model.dh_to_urdf.transpose() * rz_transposed;
  for (int i = 0; i < kNumJoints; ++i) {
    theta_offset_rad_[i] = model.joints[static_cast<std::size_t>(i)].theta_offset_rad;
  }
  lower_rad_ = model.limits.lower_rad;
  upper_rad_ = model.limits.upper_rad;
  forearm_m_ = std::hypot(opw_.a2_m, opw_.c3_m);
  phi_rad_ = std::atan2(opw_.c3_m, -opw_.a2_m);
  wrist_singularity_rad_ = model.wrist_singularity_rad;
  shoulder_singularity_m_ = model.shoulder_singularity_m;
  elbow_singularity_rad_ = model.elbow_singularity_rad;
}

KR210_KINEMATICS_HOT IkStatus InverseKinematics::solve(const Pose& target, const JointVector& seed,
                                                       IkResult& out) const noexcept {
  out.count = 0;
  out.truncated = false;
  out.status = IkStatus::invalid_input;
  if (!solvable_ || !finite_pose(target) || !seed.allFinite() || !orthonormal(target.linear())) {
    return out.status;
  }
  const OpwParameters& p = opw_;
  const JointVector& offset = theta_offset_rad_;

  // Frame 6 in DH terms, then the wrist centre: origin of frame 6 (= frames 4 and 5), c4 back
  // along its z axis.
  const Eigen::Matrix3d r06 = target.linear() * target_to_frame6_;
  const Eigen::Vector3d wc = target.translation() - p.c4_m * r06.col(2);

  // Arm plane: wc = Rz(theta1) * (r, b, .) with r = +-sqrt(x^2 + y^2 - b^2).
  const double rho2 = wc.x() * wc.x() + wc.y() * wc.y();
  const double r2 = rho2 - p.b_m * p.b_m;
  if (r2 < -kReachTolerance) {
    out.status = IkStatus::unreachable;
    return out.status;
  }
  const double r = std::sqrt(std::max(r2, 0.0));
  const bool shoulder_singular = r < shoulder_singularity_m_;

  // theta1 = azimuth - atan2(b, +-r); atan2(b, -r) = pi sign(b) - atan2(b, r) for r >= 0.
  detail::Lanes azimuth_offset;
  detail::atan2_lanes(detail::Lanes{wc.y(), p.b_m}, detail::Lanes{wc.x(), r}, azimuth_offset);
  const double azimuth = azimuth_offset[0];
  const double offset_angle[2] = {azimuth_offset[1], std::copysign(kPi, p.b_m) - azimuth_offset[1]};

  // Elbow triangle: upper arm c2, forearm k = |(a2, c3)| at angle phi in frame 3.
  const double k = forearm_m_;
  const double cos_phi = -p.a2_m / k;
  const double sin_phi = p.c3_m / k;
  const double height = p.c1_m - wc.z();
  // Squared distance from joint 2 to the wrist centre, for the wrist centre at `in_plane` from
  // the base axis in the arm plane.
  const auto span2_at = [&](double in_plane) {
    const double reach = in_plane - p.a1_m;
    return reach * reach + height * height;
  };
  // Law of cosines; the constant denominator as a factor, so the data waits for a multiply and
  // not a division.
  const double elbow_cos_scale = 1.0 / (2.0 * p.c2_m * k);
  const auto elbow_cos = [&](double span2) {
    return (span2 - p.c2_m * p.c2_m - k * k) * elbow_cos_scale;
  };

  // Per shoulder: the arm plane's signed radius, theta1 and its sine and cosine, the elbow.
  double radial[2];
  double span2[2];
  double theta1[2];
  double cos_elbow[2];
  double sin_elbow[2];
  detail::SinCos sc1[2];
  bool reachable[2];
  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    radial[shoulder] = shoulder == 0 ? r : -r;
    theta1[shoulder] = azimuth - offset_angle[shoulder];
    span2[shoulder] = span2_at(radial[shoulder]);
    double d = elbow_cos(span2[shoulder]);
    bool theta1_from_seed = false;
    if (shoulder_singular) {
      // q1 is free: keep the seed's and project the wrist centre into that arm plane, unless the
      // projection falls outside the reach (a stretched arm near the axis): then the exact q1.
      const double seed_theta1 = seed[0] + offset[0] + (shoulder == 0 ? 0.0 : kPi);
      const auto [s1, c1] = detail::sincos_exact(seed_theta1);
      const double projected = wc.x() * c1 + wc.y() * s1;
      const double span2_projected = span2_at(projected);
      const double d_projected = elbow_cos(span2_projected);
      if (std::abs(d_projected) <= 1.0 + kReachTolerance) {
        theta1[shoulder] = seed_theta1;
        theta1_from_seed = true;
        radial[shoulder] = projected;
        span2[shoulder] = span2_projected;
        d = d_projected;
      }
    }
    reachable[shoulder] = std::abs(d) <= 1.0 + kReachTolerance;
    cos_elbow[shoulder] = std::clamp(d, -1.0, 1.0);
    sin_elbow[shoulder] = std::sqrt(1.0 - cos_elbow[shoulder] * cos_elbow[shoulder]);
    // sin and cos of theta1 = azimuth - atan2(b, radial) by the difference formula, from the
    // wrist centre itself (rho^2 = radial^2 + b^2): no trig.
    sc1[shoulder] = theta1_from_seed || !(rho2 > 0.0)
                        ? detail::sincos_exact(theta1[shoulder])
                        : detail::SinCos{(wc.y() * radial[shoulder] - wc.x() * p.b_m) / rho2,
                                         (wc.x() * radial[shoulder] + wc.y() * p.b_m) / rho2};
  }
  if (!reachable[0] && !reachable[1]) {
    out.status = IkStatus::unreachable;
    return out.status;
  }
  // Elbow angle in [0, pi]: 0 is stretched (outer boundary), pi folded (inner boundary).
  detail::Lanes elbow_angle;
  detail::atan2_lanes(detail::Lanes{sin_elbow[0], sin_elbow[1]},
                      detail::Lanes{cos_elbow[0], cos_elbow[1]}, elbow_angle);

  // The four arm branches, lane 2 shoulder + elbow; the second elbow has the negative sine.
  const Quad radial_q{radial[0], radial[0], radial[1], radial[1]};
  const Quad cos_e{cos_elbow[0], cos_elbow[0], cos_elbow[1], cos_elbow[1]};
  const Quad sin_e{sin_elbow[0], -sin_elbow[0], sin_elbow[1], -sin_elbow[1]};
  const Quad s1{sc1[0].s, sc1[0].s, sc1[1].s, sc1[1].s};
  const Quad c1{sc1[0].c, sc1[0].c, sc1[1].c, sc1[1].c};
  // theta2 = atan2(height, reach) - atan2(w, u) for the elbow's (u, w) in frame 2, as one atan2
  // of the difference.
  const Quad reach = radial_q - p.a1_m;
  const Quad u = p.c2_m + k * cos_e;
  const Quad w = k * sin_e;
  const Quad y2 = height * u - reach * w;
  const Quad x2 = reach * u + height * w;
  Quad theta2;
  detail::atan2_lanes(y2, x2, theta2);
  // |(x2, y2)| = |(reach, height)| |(u, w)|, and both are the distance from joint 2 to the wrist
  // centre: the norm is span2, without a square root. (At the boundary, where cos_elbow was
  // clamped by up to kReachTolerance, it is off by as much; those solutions are singular.)
  // span2 is zero only if c2 = k and the wrist centre sits on the joint 2 axis: that shoulder's
  // branches are dropped.
  const double divisor[2] = {span2[0] > 0.0 ? span2[0] : 1.0, span2[1] > 0.0 ? span2[1] : 1.0};
  const Quad norm2{divisor[0], divisor[0], divisor[1], divisor[1]};
  const Quad s2 = y2 / norm2;
  const Quad c2 = x2 / norm2;
  // theta3 = elbow angle - phi; its sine and cosine by the difference formulas.
  const Quad theta3 =
      Quad{elbow_angle[0], -elbow_angle[0], elbow_angle[1], -elbow_angle[1]} - phi_rad_;
  const Quad s3 = sin_e * cos_phi - cos_e * sin_phi;
  const Quad c3 = cos_e * cos_phi + sin_e * sin_phi;
  // R03 = Rz(theta1) Rx(-pi/2) Rz(theta2 + theta3), the twists of the OPW structure that
  // opw_parameters checked; theta2 + theta3 by the sum formulas. Its columns are
  // (c1 c23, s1 c23, -s23), (-c1 s23, -s1 s23, -c23), (-s1, c1, 0), so row i of R36 = R03^T R06
  // is column i of R03 times R06.
  // R36 = Rx(-pi/2) Rz(t4) Rx(pi/2) Rz(t5) Rx(-pi/2) Rz(t6) = Rx(-pi/2) Rz(t4) Ry(-t5) Rz(t6),
  // so m = Rx(pi/2) R36 (rows 0, -2 and 1 of R36) is Z-Y-Z with the middle angle beta = -t5.
  const Quad s23 = s2 * c3 + c2 * s3;
  const Quad c23 = c2 * c3 - s2 * s3;
  Quad m[3][3];
  for (int j = 0; j < 3; ++j) {
    const Quad in_plane = c1 * r06(0, j) + s1 * r06(1, j);
    m[0][j] = c23 * in_plane - s23 * r06(2, j);
    m[1][j] = s1 * r06(0, j) - c1 * r06(1, j);
    m[2][j] = -s23 * in_plane - c23 * r06(2, j);
  }
  Quad sin_beta;
  detail::sqrt_lanes(m[0][2] * m[0][2] + m[1][2] * m[1][2], sin_beta);
  Quad beta;  // [0, pi]
  Quad theta4;
  Quad theta6;
  detail::atan2_lanes(sin_beta, m[2][2], beta);
  detail::atan2_lanes(m[1][2], m[0][2], theta4);
  detail::atan2_lanes(m[2][1], -m[2][0], theta6);
  const QuadBits wrist_singular = detail::less_mask(beta, Quad{} + wrist_singularity_rad_);
  bool any_wrist_singular = false;
  for (int lane = 0; lane < 4; ++lane) {
    any_wrist_singular = any_wrist_singular || wrist_singular[lane] != 0U;
  }

  // The joints of the four arms, and of their wrists unflipped and flipped (q4 + pi, -q5,
  // q6 + pi). q = theta - offset.
  JointCandidates arm[3];
  candidates(Quad{theta1[0], theta1[0], theta1[1], theta1[1]} - offset[0], lower_rad_[0],
             upper_rad_[0], arm[0]);
  candidates(theta2 - offset[1], lower_rad_[1], upper_rad_[1], arm[1]);
  candidates(theta3 - offset[2], lower_rad_[2], upper_rad_[2], arm[2]);
  Quad q4 = theta4 - offset[3];
  Quad q5 = -beta - offset[4];
  Quad q6 = theta6 - offset[5];
  if (any_wrist_singular) {
    // q5 = 0: only theta4 + theta6 is defined. Keep q4 at the seed, the rest goes to q6.
    Quad sum;
    detail::atan2_lanes(m[1][0] - m[0][1], m[0][0] + m[1][1], sum);
    q4 = detail::select(wrist_singular, Quad{} + seed[3], q4);
    q5 = detail::select(wrist_singular, Quad{} + (0.0 - offset[4]), q5);  // +0, never -0
    q6 = detail::select(wrist_singular, sum - (seed[3] + offset[3]) - offset[5], q6);
  }
  JointCandidates wrist[2][3];
  candidates(q4, lower_rad_[3], upper_rad_[3], wrist[0][0]);
  candidates(q5, lower_rad_[4], upper_rad_[4], wrist[0][1]);
  candidates(q6, lower_rad_[5], upper_rad_[5], wrist[0][2]);
  candidates((theta4 + kPi) - offset[3], lower_rad_[3], upper_rad_[3], wrist[1][0]);
  candidates(beta - offset[4], lower_rad_[4], upper_rad_[4], wrist[1][1]);
  candidates((theta6 + kPi) - offset[5], lower_rad_[5], upper_rad_[5], wrist[1][2]);

  // How many combinations of in-limit values each branch has.
  const Quad arm_combinations = arm[0].count * arm[1].count * arm[2].count;
  const Quad combinations[2] = {
      arm_combinations * wrist[0][0].count * wrist[0][1].count * wrist[0][2].count,
      arm_combinations * wrist[1][0].count * wrist[1][1].count * wrist[1][2].count};

  // Shoulder, elbow, flip: the order of the solutions.
  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    if (!reachable[shoulder] || !(span2[shoulder] > 0.0)) {
      continue;
    }
    const bool elbow_singular = elbow_angle[shoulder] <= elbow_singularity_rad_ ||
                                kPi - elbow_angle[shoulder] <= elbow_singularity_rad_;
    const int elbows = sin_elbow[shoulder] > 0.0 ? 2 : 1;
    for (int elbow = 0; elbow < elbows; ++elbow) {
      const int lane = 2 * shoulder + elbow;
      const bool flips = wrist_singular[lane] == 0U;
      const bool singular = shoulder_singular || elbow_singular || !flips ||
                            kPi - beta[lane] < wrist_singularity_rad_;
      emit(arm, wrist[0], lane, combinations[0][lane] > 0.0, singular, out);
      if (flips) {
        emit(arm, wrist[1], lane, combinations[1][lane] > 0.0, singular, out);
      }
    }
  }
  out.status = out.count > 0 ? IkStatus::ok : IkStatus::unreachable;
  return out.status;
}

IkStatus inverse(const RobotModel& model, const Pose& target, const JointVector& seed,
                 IkResult& out) noexcept {
  return InverseKinematics(model).solve(target, seed, out);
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
