#include "kr210/server/jog.hpp"

#include "kr210/kinematics/kinematics.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

namespace kr210::server {

JogHook::JogHook(const kinematics::RobotModel& model, const JogLimits& limits, double period_s)
    : model_(model),
      limits_(limits),
      period_s_(period_s),
      vmax_(model.limits.velocity_rad_s * limits.joint_velocity_fraction),
      amax_(model.limits.acceleration_rad_s2 * limits.joint_acceleration_fraction),
      ring_(64) {}

SceneJogGuard::SceneJogGuard(const config::RobotConfig& robot, const config::SceneConfig& scene)
    : robot_(robot),
      check_(robot, scene),
      clearance_m_(scene.task.clearance_m),
      opening_m_(robot.gripper.gap_at_zero_m - 2.0 * robot.gripper.open_command_m) {}

bool SceneJogGuard::clear(const kinematics::JointVector& q, const char*& part,
                          const char*& obstacle) noexcept {
  const control::Carry carry =
      control::carry_at_opening(robot_, opening_m_.load(std::memory_order_relaxed));
  const collision::Contact c =
      check_.contact(q, carry, clearance_m_.load(std::memory_order_relaxed));
  part = c.part;
  obstacle = c.other;
  return !c.collides;
}

bool JogHook::braking_path_clear(const kinematics::JointVector& v) noexcept {
  // kLookaheadCycles on towards v within the ramp, then the ramp down to rest: each joint moves
  // monotonically from q_ to q_stop, so the middle and the end of the segment stand for the path.
  // One period of slack for the discrete ramp.
  const double h = kLookaheadCycles * period_s_;
  kinematics::JointVector q_stop;
  for (int i = 0; i < kinematics::kNumJoints; ++i) {
    const double qd_ahead = qd_[i] + std::clamp(v[i] - qd_[i], -amax_[i] * h, amax_[i] * h);
    const double q_ahead = q_[i] + 0.5 * (qd_[i] + qd_ahead) * h;
    q_stop[i] = q_ahead + qd_ahead * std::abs(qd_ahead) / (2.0 * amax_[i]) + qd_ahead * period_s_;
  }
  const char* part = "";
  const char* obstacle = "";
  for (const double s : {0.5, 1.0}) {
    if (!guard_->clear(q_ + s * (q_stop - q_), part, obstacle)) {
      if (!blocked_) {
        stop_part_.store(part, std::memory_order_relaxed);
        stop_obstacle_.store(obstacle, std::memory_order_relaxed);
        stop_count_.fetch_add(1, std::memory_order_release);
      }
      blocked_ = true;
      return false;
    }
  }
  blocked_ = false;
  return true;
}

bool JogHook::command(const JogCommand& command) noexcept {
  if (command.kind != JogCommand::Kind::stop) {
    active_.store(true, std::memory_order_release);  // seen at once by the caller's next check
  }
  return ring_.try_push(command);
}

void JogHook::reset() noexcept {
  reset_.store(true, std::memory_order_release);
  active_.store(false, std::memory_order_release);
}

void JogHook::on_cycle_state(control::MotionMode motion, control::SafetyState safety) noexcept {
  may_drive_ = motion == control::MotionMode::idle && safety == control::SafetyState::ok;
  if (next_ != nullptr) {
    next_->on_cycle_state(motion, safety);
  }
}

void JogHook::on_cycle(double t_s, const hal::JointState& measured,
                       control::JointState& setpoint) noexcept {
  if (reset_.exchange(false, std::memory_order_acq_rel)) {
    driving_ = false;
    current_ = JogCommand{};
    renewed_s_ = -1.0;
    cycles_ = 0;
  }
  ++cycles_;
  JogCommand c;
  while (ring_.try_pop(c)) {
    current_ = c;
    renewed_s_ = t_s;
  }
  if (!may_drive_) {
    // A fault's stop, a hold or a motion of the controller: let go and forget the command.
    driving_ = false;
    current_ = JogCommand{};
    active_.store(false, std::memory_order_release);
  } else if (cycles_ > 2 && inject_.exchange(false, std::memory_order_acq_rel)) {
    // One cycle's step of twice joint 1's velocity limit: the supervisor's own check trips. Not
    // in the controller's first cycle, whose command has no previous one to be rated against.
    setpoint.q[0] += 2.0 * model_.limits.velocity_rad_s[0] * period_s_;
    driving_ = false;
    current_ = JogCommand{};
  } else {
    if (!driving_) {
      q_ = setpoint.q;
      qd_.setZero();
    }
    const bool lapsed = renewed_s_ < 0.0 || t_s - renewed_s_ > limits_.deadman_s;
    kinematics::JointVector v = kinematics::JointVector::Zero();
    if (!lapsed && current_.kind == JogCommand::Kind::joint && current_.axis >= 0 &&
        current_.axis < kinematics::kNumJoints) {
      v[current_.axis] = std::clamp(current_.fraction, -1.0, 1.0) * vmax_[current_.axis];
    } else if (!lapsed && current_.kind == JogCommand::Kind::cartesian) {
      Eigen::Matrix<double, 6, 1> twist;
      const auto& f = current_.twist_fraction;
      Eigen::Vector3d lin = Eigen::Vector3d(f[0], f[1], f[2]) * limits_.linear_m_s;
      Eigen::Vector3d ang = Eigen::Vector3d(f[3], f[4], f[5]) * limits_.angular_rad_s;
      if (current_.tool_frame) {
        const Eigen::Matrix3d r = kinematics::forward(model_, q_).rotation();
        lin = r * lin;
        ang = r * ang;
      }
      twist << lin, ang;
      // Damped least squares: bounded joint rates through (and near) singularities.
      const kinematics::Jacobian j = kinematics::jacobian(model_, q_);
      constexpr double kDamping2 = 0.05 * 0.05;
      const Eigen::Matrix<double, 6, 6> jjt =
          j * j.transpose() + kDamping2 * Eigen::Matrix<double, 6, 6>::Identity();
      v = j.transpose() * jjt.ldlt().solve(twist);
      double scale = 1.0;
      for (int i = 0; i < kinematics::kNumJoints; ++i) {
        scale = std::max(scale, std::abs(v[i]) / vmax_[i]);
      }
      v /= scale;
      if (!v.allFinite()) {
        v.setZero();
      }
    }
    // Brake before the limits: the speed from which the ramp stops inside the margin.
    for (int i = 0; i < kinematics::kNumJoints; ++i) {
      const double a = 0.9 * amax_[i];
      const double up = model_.limits.upper_rad[i] - limits_.limit_margin_rad - q_[i];
      const double down = q_[i] - (model_.limits.lower_rad[i] + limits_.limit_margin_rad);
      v[i] = std::min(v[i], std::sqrt(2.0 * a * std::max(0.0, up)));
      v[i] = std::max(v[i], -std::sqrt(2.0 * a * std::max(0.0, down)));
    }
    // Stop short of the scene (the guard): brake now where going on would not stay clear.
    if (guard_ != nullptr && !v.isZero(0.0) && !braking_path_clear(v)) {
      v.setZero();
    }
    const double dt = period_s_;
    kinematics::JointVector qd_new;
    for (int i = 0; i < kinematics::kNumJoints; ++i) {
      qd_new[i] = qd_[i] + std::clamp(v[i] - qd_[i], -amax_[i] * dt, amax_[i] * dt);
    }
    const bool commanded = !v.isZero(0.0);
    if (commanded || !qd_.isZero(0.0) || driving_) {
      const kinematics::JointVector qdd = (qd_new - qd_) / dt;
      q_ += 0.5 * (qd_ + qd_new) * dt;
      qd_ = qd_new;
      setpoint.q = q_;
      setpoint.qd = qd_;
      setpoint.qdd = qdd;
      driving_ = commanded || !qd_.isZero(0.0);
    }
    active_.store(driving_ || (!lapsed && current_.kind != JogCommand::Kind::stop),
                  std::memory_order_release);
    if (lapsed) {
      current_ = JogCommand{};
    }
  }
  if (next_ != nullptr) {
    next_->on_cycle(t_s, measured, setpoint);
  }
}

}  // namespace kr210::server
