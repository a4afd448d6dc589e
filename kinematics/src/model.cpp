// The KR210 defaults and the OPW view of a DH table.
#include "kr210/kinematics/model.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <cmath>
#include <limits>

namespace kr210::kinematics {

RobotModel kr210_defaults() {
  // Keep in step with config/kr210.yaml (a test compares the two); sources are given there.
  constexpr double kHalfPi = kPi / 2.0;
  RobotModel m;
  m.joints = {{
      {0.0, 0.0, 0.75, 0.0},
      {-kHalfPi, 0.35, 0.0, -kHalfPi},
      {0.0, 1.25, 0.0, 0.0},
      {-kHalfPi, -0.054, 1.5, 0.0},
      {kHalfPi, 0.0, 0.0, 0.0},
      {-kHalfPi, 0.0, 0.0, 0.0},
  }};
  m.tool = {0.0, 0.0, 0.303, 0.0};
  m.dh_to_urdf = rotation_from_rpy(0.0, deg_to_rad(-90.0), deg_to_rad(180.0));
  const JointVector lower_deg{-185.0, -45.0, -210.0, -350.0, -125.0, -350.0};
  const JointVector upper_deg{185.0, 85.0, 65.0, 350.0, 125.0, 350.0};
  const JointVector velocity_deg_s{123.0, 115.0, 112.0, 179.0, 172.0, 219.0};
  for (int i = 0; i < kNumJoints; ++i) {
    m.limits.lower_rad[i] = deg_to_rad(lower_deg[i]);
    m.limits.upper_rad[i] = deg_to_rad(upper_deg[i]);
    m.limits.velocity_rad_s[i] = deg_to_rad(velocity_deg_s[i]);
  }
  m.limits.acceleration_rad_s2 << 6.0, 6.0, 6.0, 12.0, 12.0, 15.0;
  m.limits.jerk_rad_s3 << 30.0, 30.0, 30.0, 60.0, 60.0, 75.0;
  m.selection_weights = JointVector::Ones();
  m.wrist_singularity_rad = 1e-3;
  m.shoulder_singularity_m = 1e-3;
  m.elbow_singularity_rad = 1e-3;
  return m;
}

std::optional<OpwParameters> opw_parameters(const RobotModel& model) noexcept {
  // The structure the closed-form solver is written for, to within rounding of the file values.
  constexpr double kTolerance = 1e-12;
  constexpr double kHalfPi = kPi / 2.0;
  constexpr double kAlpha[kNumJoints] = {0.0, -kHalfPi, 0.0, -kHalfPi, kHalfPi, -kHalfPi};
  // Called on every IK, so the tests are cheap: a NaN or infinity fails `near` by itself (every
  // comparison with NaN is false, inf - expected is inf), and `finite` is one comparison.
  const auto near = [](double value, double expected) {
    return std::abs(value - expected) <= kTolerance;
  };
  const auto finite = [](double value) {
    return std::abs(value) <= std::numeric_limits<double>::max();
  };
  const auto& j = model.joints;
  bool ok = true;
  for (std::size_t i = 0; i < j.size(); ++i) {
    ok = ok && near(j[i].alpha_rad, kAlpha[i]) && finite(j[i].a_m) && finite(j[i].d_m) &&
         finite(j[i].theta_offset_rad);
  }
  ok = ok && near(j[0].a_m, 0.0) && near(j[4].a_m, 0.0) && near(j[5].a_m, 0.0) &&
       near(j[4].d_m, 0.0) && near(j[5].d_m, 0.0) && near(model.tool.alpha_rad, 0.0) &&
       near(model.tool.a_m, 0.0) && finite(model.tool.d_m) && finite(model.tool.theta_offset_rad);
  if (!ok) {
    return std::nullopt;
  }
  OpwParameters p;
  p.a1_m = j[1].a_m;
  p.a2_m = -j[3].a_m;
  p.b_m = j[1].d_m + j[2].d_m;
  p.c1_m = j[0].d_m;
  p.c2_m = j[2].a_m;
  p.c3_m = j[3].d_m;
  p.c4_m = model.tool.d_m;
  // OPW zero: upper arm straight up (DH theta2 = -pi/2) and forearm along it (theta3 = -pi/2).
  p.offsets_rad[0] = -j[0].theta_offset_rad;
  p.offsets_rad[1] = -kHalfPi - j[1].theta_offset_rad;
  p.offsets_rad[2] = -kHalfPi - j[2].theta_offset_rad;
  p.offsets_rad[3] = -j[3].theta_offset_rad;
  p.offsets_rad[4] = -j[4].theta_offset_rad;
  p.offsets_rad[5] = -j[5].theta_offset_rad;
  if (p.c2_m <= 0.0 || p.a2_m * p.a2_m + p.c3_m * p.c3_m <= 0.0) {
    return std::nullopt;
  }
  return p;
}

}  // namespace kr210::kinematics
