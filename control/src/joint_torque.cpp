// Joint torques of a planned motion (see joint_torque.hpp).
#include "joint_torque.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace kr210::control::detail {
namespace {

constexpr int kArm = kinematics::kNumJoints;
constexpr double kGravity = 9.81;
constexpr double kStepS = 0.002;  ///< central-difference step of the accelerations

struct Links {
  std::array<kinematics::Pose, 8> frames;  ///< base_link, link_1 .. link_6, gripper_link
  std::array<Eigen::Vector3d, 8> com;      ///< centres of mass in base_link
  std::array<Eigen::Vector3d, kArm> axis;  ///< joint axes in base_link
};

void links_at(const config::RobotConfig& robot, const kinematics::JointVector& q,
              Links& out) noexcept {
  config::urdf_link_frames(robot, q, out.frames);
  for (std::size_t i = 0; i < out.frames.size(); ++i) {
    out.com[i] = out.frames[i] * robot.links[i].com_m;
  }
  for (int j = 0; j < kArm; ++j) {
    const auto child = static_cast<std::size_t>(j + 1);
    out.axis[static_cast<std::size_t>(j)] =
        out.frames[child].linear() * robot.urdf_joints[static_cast<std::size_t>(j)].axis;
  }
}

/// Angular velocity of frame i (1..7) from the joint velocities.
Eigen::Vector3d omega(const Links& l, const kinematics::JointVector& qd, std::size_t i) noexcept {
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < static_cast<std::size_t>(kArm) && j + 1 <= i; ++j) {
    w += l.axis[j] * qd[static_cast<int>(j)];
  }
  return w;
}

}  // namespace

kinematics::JointVector JointTorques::at(const motion::Trajectory& trajectory,
                                         double t_s) const noexcept {
  kinematics::JointVector gravity;
  return at(trajectory, t_s, gravity);
}

kinematics::JointVector JointTorques::at(const motion::Trajectory& trajectory, double t_s,
                                         kinematics::JointVector& gravity_nm) const noexcept {
  const double duration = trajectory.duration_s();
  const double t = std::clamp(t_s, 0.0, duration);
  motion::JointState s0;
  trajectory.sample(t, s0);
  // The neighbouring states from the sample's own velocity and acceleration (exact to second
  // order, also at the ends, where sampling would clamp).
  motion::JointState sm;
  motion::JointState sp;
  const double h = kStepS;
  sm.q = s0.q - h * s0.qd + 0.5 * h * h * s0.qdd;
  sp.q = s0.q + h * s0.qd + 0.5 * h * h * s0.qdd;
  sm.qd = s0.qd - h * s0.qdd;
  sp.qd = s0.qd + h * s0.qdd;
  Links l0;
  Links lm;
  Links lp;
  links_at(robot_, s0.q, l0);
  links_at(robot_, sm.q, lm);
  links_at(robot_, sp.q, lp);
  // Per moving link: the force m (a - g) at its centre of mass and the rate of its angular
  // momentum I alpha + w x I w (world frame), summed from the tip down for each joint.
  std::array<Eigen::Vector3d, 8> force;
  std::array<Eigen::Vector3d, 8> weight;
  std::array<Eigen::Vector3d, 8> moment;
  const Eigen::Vector3d g(0.0, 0.0, -kGravity);
  for (std::size_t i = 1; i < l0.frames.size(); ++i) {
    const auto& link = robot_.links[i];
    const Eigen::Vector3d a = (lp.com[i] - 2.0 * l0.com[i] + lm.com[i]) / (kStepS * kStepS);
    force[i] = link.mass_kg * (a - g);
    weight[i] = -link.mass_kg * g;
    const Eigen::Vector3d w = omega(l0, s0.qd, i);
    const Eigen::Vector3d alpha = (omega(lp, sp.qd, i) - omega(lm, sm.qd, i)) / (2.0 * kStepS);
    const Eigen::Matrix3d& r = l0.frames[i].linear();
    const Eigen::Matrix3d inertia = r * link.inertia_diag_kg_m2.asDiagonal() * r.transpose();
    moment[i] = inertia * alpha + w.cross(inertia * w);
  }
  // The payload rides on link_6 (index 6): one more body below every joint.
  constexpr std::size_t kFlange = 6;
  const bool loaded = payload_.mass_kg > 0.0;
  Eigen::Vector3d payload_com = Eigen::Vector3d::Zero();
  Eigen::Vector3d payload_force = Eigen::Vector3d::Zero();
  Eigen::Vector3d payload_weight = Eigen::Vector3d::Zero();
  Eigen::Vector3d payload_moment = Eigen::Vector3d::Zero();
  if (loaded) {
    payload_com = l0.frames[kFlange] * payload_.cog_m;
    const Eigen::Vector3d a = (lp.frames[kFlange] * payload_.cog_m - 2.0 * payload_com +
                               lm.frames[kFlange] * payload_.cog_m) /
                              (kStepS * kStepS);
    payload_force = payload_.mass_kg * (a - g);
    payload_weight = -payload_.mass_kg * g;
    const Eigen::Vector3d w = omega(l0, s0.qd, kFlange);
    const Eigen::Vector3d alpha =
        (omega(lp, sp.qd, kFlange) - omega(lm, sm.qd, kFlange)) / (2.0 * kStepS);
    const Eigen::Matrix3d& r = l0.frames[kFlange].linear();
    const Eigen::Matrix3d inertia = r * payload_.inertia_diag_kg_m2.asDiagonal() * r.transpose();
    payload_moment = inertia * alpha + w.cross(inertia * w);
  }
  kinematics::JointVector tau = kinematics::JointVector::Zero();
  for (int j = 0; j < kArm; ++j) {
    const auto child = static_cast<std::size_t>(j + 1);
    const Eigen::Vector3d o = l0.frames[child].translation();
    Eigen::Vector3d total = Eigen::Vector3d::Zero();
    Eigen::Vector3d still = Eigen::Vector3d::Zero();
    for (std::size_t i = child; i < l0.frames.size(); ++i) {
      total += (l0.com[i] - o).cross(force[i]) + moment[i];
      still += (l0.com[i] - o).cross(weight[i]);
    }
    if (loaded) {
      total += (payload_com - o).cross(payload_force) + payload_moment;
      still += (payload_com - o).cross(payload_weight);
    }
    tau[j] = l0.axis[static_cast<std::size_t>(j)].dot(total);
    gravity_nm[j] = l0.axis[static_cast<std::size_t>(j)].dot(still);
  }
  return tau;
}

TorquePeak torque_peak(const JointTorques& torques, const motion::Trajectory& trajectory,
                       const kinematics::JointVector& limit_nm, double budget,
                       double step_s) noexcept {
  TorquePeak peak;
  const double duration = trajectory.duration_s();
  const int samples = static_cast<int>(std::ceil(duration / step_s));
  kinematics::JointVector gravity;
  for (int k = 0; k <= samples; ++k) {
    const double t = std::min(duration, k * step_s);
    const kinematics::JointVector tau = torques.at(trajectory, t, gravity);
    for (int j = 0; j < kArm; ++j) {
      if (!(limit_nm[j] > 0.0)) {
        continue;
      }
      if (std::abs(tau[j]) / limit_nm[j] > peak.ratio) {
        peak.ratio = std::abs(tau[j]) / limit_nm[j];
        peak.joint = j;
        peak.t_s = t;
        peak.torque_nm = tau[j];
      }
      // Time-scaled by s, the motion's velocity and acceleration terms scale by s^2, gravity
      // stays: |g + s^2 d| <= budget * limit bounds s^2.
      const double allowed = budget * limit_nm[j];
      const double g = gravity[j];
      const double d = tau[j] - g;
      double bound = 0.0;
      if (std::abs(g) >= allowed) {
        bound = 0.0;
      } else if (std::abs(d) < 1e-9) {
        bound = 1.0;
      } else {
        bound = (g * d >= 0.0 ? allowed - std::abs(g) : allowed + std::abs(g)) / std::abs(d);
      }
      peak.max_speed_scale = std::min(peak.max_speed_scale, std::sqrt(std::min(1.0, bound)));
    }
  }
  return peak;
}

}  // namespace kr210::control::detail
