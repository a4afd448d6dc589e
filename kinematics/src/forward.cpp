// Forward kinematics, Jacobian and rotation helpers of the KR210 (modified DH, URDF output).
#include "kr210/kinematics/kinematics.hpp"
#include "trig.hpp"

#include <cmath>

namespace kr210::kinematics {

using detail::sincos_exact;

Pose dh_transform(const DhRow& row, double q_rad) noexcept {
  detail::Frame t;
  detail::apply_dh(t, row, q_rad);
  Pose out;
  detail::store(t, out);
  return out;
}

namespace {

/// True when closed_form_gripper applies: the KR210's twists (has_kr210_twists) and a tool row
/// that only translates (alpha = theta = 0), whatever the lengths and joint offsets.
[[gnu::always_inline]] inline bool has_closed_form(const RobotModel& model) noexcept {
  return detail::has_kr210_twists(model.joints) &&
         (detail::bits_of(model.tool.alpha_rad) | detail::bits_of(model.tool.theta_offset_rad)) ==
             0U;
}

/// The gripper pose of a has_closed_form model, written to `out`. Returns false, with `out`
/// untouched, when a joint is beyond the bounded trig or not finite (chain() takes those).
///
/// The same product as chain() and the tool row, in fewer dependent steps (row i: ai, di):
/// - Joints 2 and 3 turn about parallel axes, so frame 3's rotation depends on their sum only,
///   and c23, s23 come from a trig lane of their own: x3 = (c1 c23, s1 c23, -s23),
///   y3 = (-c1 s23, -s1 s23, -c23), z3 = (-s1, c1, 0), origin
///   (a0 + c1 u - s1 w, s1 u + c1 w, d0 - a2 s2) with u = a1 + a2 c2, w = d1 + d2.
/// - Joints 4 and 5 are two chain steps.
/// - Joint 6 (twist -pi/2), the tool row and the DH-to-URDF rotation C are one step: column j of
///   the gripper's rotation is x5 (c6 C0j - s6 C1j) - z5 (s6 C0j + c6 C1j) + y5 C2j, its origin
///   p5 + (a5 + at c6) x5 - at s6 z5 + (d5 + dt) y5. Those factors need joint 6 only and are
///   ready long before frame 5.
/// Frame 3 is a multiply-add away from the sines instead of three chain steps, and the URDF
/// rotation costs no step of its own.
[[gnu::always_inline]] inline bool closed_form_gripper(const RobotModel& model,
                                                       const JointVector& q, Pose& out) noexcept {
  using detail::Column;
  using detail::Lanes;
  using detail::Quad;
  const auto& rows = model.joints;
  const detail::SixLanes angle{Quad{q[0], q[1], q[1] + q[2], q[3]}, Lanes{q[4], q[5]}};
  const detail::SixLanes offset{
      Quad{rows[0].theta_offset_rad, rows[1].theta_offset_rad,
           rows[1].theta_offset_rad + rows[2].theta_offset_rad, rows[3].theta_offset_rad},
      Lanes{rows[4].theta_offset_rad, rows[5].theta_offset_rad}};
  detail::SixLanes s;
  detail::SixLanes c;
  if (!detail::sincos_six(angle, offset, s, c)) {
    return false;
  }
  // Frame 3 from the arm pass's lanes (c1, c2, c23, c4) and (s1, s2, s23, s4) by in-lane
  // shuffles and blends: (c1, s1, c23, s23), (s1, c1, s23, c23), (c1, s1, 0, 0).
  const Quad cs = __builtin_shufflevector(c.first, s.first, 0, 4, 2, 6);
  const Quad sc = __builtin_shufflevector(s.first, c.first, 0, 4, 2, 6);
  const Column cs1 = __builtin_shufflevector(cs, Column{}, 0, 1, 6, 7);
  // z3 = (-s1, c1, 0, 0): a blend and the sign of lane 0 flipped.
  constexpr detail::QuadBits kSignOfX{detail::kSignBit, 0U, 0U, 0U};
  const Column z3 = __builtin_bit_cast(
      Column,
      __builtin_bit_cast(detail::QuadBits, __builtin_shufflevector(sc, Column{}, 0, 1, 6, 7)) ^
          kSignOfX);
  const double c23 = c.first[2];
  const double s23 = s.first[2];
  const double u = rows[1].a_m + rows[2].a_m * c.first[1];
  const double w = rows[1].d_m + rows[2].d_m;
  detail::Frame t{
      cs1 * c23 - __builtin_shufflevector(Column{}, sc, 0, 1, 6, 3),
      -(cs1 * s23 + __builtin_shufflevector(Column{}, cs, 0, 1, 6, 3)), z3,
      u * cs1 + w * z3 + Column{rows[0].a_m, 0.0, rows[0].d_m - rows[2].a_m * s.first[1], 0.0}};
  detail::apply_dh_twist<-1>(t, rows[3], {s.first[3], c.first[3]});
  detail::apply_dh_twist<1>(t, rows[4], {s.last[0], c.last[0]});
  const double c6 = c.last[1];
  const double s6 = s.last[1];
  const Eigen::Matrix3d& m = model.dh_to_urdf;
  Column column[3];
#pragma GCC unroll 3
  for (int j = 0; j < 3; ++j) {
    column[j] =
        t.x * (c6 * m(0, j) - s6 * m(1, j)) - t.z * (s6 * m(0, j) + c6 * m(1, j)) + t.y * m(2, j);
  }
  detail::store_columns(column,
                        t.p + (rows[5].a_m + model.tool.a_m * c6) * t.x -
                            (model.tool.a_m * s6) * t.z + (rows[5].d_m + model.tool.d_m) * t.y,
                        out);
  return true;
}

/// forward() by the chain product, for every other table and for joints beyond the bounded
/// trig. Out of line: inlined, its registers and constants were set up on every call of the
/// common case too.
[[gnu::noinline]] KR210_KINEMATICS_HOT void forward_chain(const RobotModel& model,
                                                          const JointVector& q,
                                                          Pose& out) noexcept {
  detail::SinCos theta[kNumJoints];
  detail::sincos_joints(model.joints, q, theta);
  detail::Frame t;
  detail::chain(t, model.joints, theta, [](int, const detail::Frame&) {});
  detail::apply_dh(t, model.tool, 0.0);
  detail::store(t, out, &model.dh_to_urdf);
}

}  // namespace

// Flattened: GCC at -O2 kept the small helpers out of line (calls, spills).
KR210_KINEMATICS_HOT Pose forward(const RobotModel& model, const JointVector& q) noexcept {
  Pose out;
  if (!has_closed_form(model) || !closed_form_gripper(model, q, out)) {
    forward_chain(model, q, out);
  }
  return out;
}

KR210_KINEMATICS_HOT void forward_all(const RobotModel& model, const JointVector& q,
                                      LinkFrames& out) noexcept {
  detail::SinCos theta[kNumJoints];
  detail::sincos_joints(model.joints, q, theta);
  detail::Frame t;
  detail::chain(t, model.joints, theta, [&out](int i, const detail::Frame& frame) {
    detail::store(frame, out.frames[static_cast<std::size_t>(i)]);
  });
  detail::apply_dh(t, model.tool, 0.0);
  detail::store(t, out.frames[kNumJoints], &model.dh_to_urdf);
}

Jacobian jacobian(const RobotModel& model, const JointVector& q) noexcept {
  LinkFrames frames;
  forward_all(model, q, frames);
  const Eigen::Vector3d tip = frames.frames[kNumJoints].translation();
  Jacobian j;
  for (int i = 0; i < kNumJoints; ++i) {
    // Modified DH: joint i turns about z of frame i, through the origin of frame i.
    const Pose& frame = frames.frames[static_cast<std::size_t>(i)];
    const Eigen::Vector3d axis = frame.linear().col(2);
    j.block<3, 1>(0, i) = axis.cross(tip - frame.translation());
    j.block<3, 1>(3, i) = axis;
  }
  return j;
}

double manipulability(const RobotModel& model, const JointVector& q) noexcept {
  // For a square Jacobian sqrt(det(J J^T)) = |det J|, which avoids the product and the root.
  return std::abs(jacobian(model, q).determinant());
}

Eigen::Matrix3d rotation_from_rpy(double roll_rad, double pitch_rad, double yaw_rad) noexcept {
  const auto [sr, cr] = sincos_exact(roll_rad);
  const auto [sp, cp] = sincos_exact(pitch_rad);
  const auto [sy, cy] = sincos_exact(yaw_rad);
  Eigen::Matrix3d r;
  // clang-format off
  r << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
       sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
       -sp,     cp * sr,                cp * cr;
  // clang-format on
  return r;
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& r) noexcept {
  const double cos_pitch = std::hypot(r(0, 0), r(1, 0));
  const double pitch = std::atan2(-r(2, 0), cos_pitch);
  // Below this cos(pitch) roll and yaw are one rotation about z; give it all to yaw.
  constexpr double kGimbalLock = 1e-12;
  if (cos_pitch < kGimbalLock) {
    return {0.0, pitch, std::atan2(-r(0, 1), r(1, 1))};
  }
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

}  // namespace kr210::kinematics
