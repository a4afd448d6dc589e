// The pick-and-place planner's joint-torque estimate (control/src/joint_torque.*, internal) against
// independent physics: holding torques as the slope of the potential energy (virtual work), and
// the power balance sum(tau * qd) = dE/dt along a moving PTP.
#include "../../control/src/joint_torque.hpp"

#include "kr210/motion/trajectory.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>

namespace {

using kr210::testing::shipped::robot;

using kr210::kinematics::JointVector;

constexpr double kG = 9.81;

/// Potential and kinetic energy of the moving links at joint positions q, and q_next one dt on.
double potential(const JointVector& q) {
  std::array<kr210::kinematics::Pose, 8> frames;
  kr210::config::urdf_link_frames(robot(), q, frames);
  double v = 0.0;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    v += robot().links[i].mass_kg * kG * (frames[i] * robot().links[i].com_m).z();
  }
  return v;
}

/// Kinetic energy by finite differences of the link poses between qa and qb, dt apart.
double kinetic(const JointVector& qa, const JointVector& qb, double dt) {
  std::array<kr210::kinematics::Pose, 8> a;
  std::array<kr210::kinematics::Pose, 8> b;
  kr210::config::urdf_link_frames(robot(), qa, a);
  kr210::config::urdf_link_frames(robot(), qb, b);
  double t = 0.0;
  for (std::size_t i = 1; i < a.size(); ++i) {
    const auto& link = robot().links[i];
    const Eigen::Vector3d v = (b[i] * link.com_m - a[i] * link.com_m) / dt;
    const Eigen::AngleAxisd turn(b[i].linear() * a[i].linear().transpose());
    const Eigen::Vector3d w = turn.axis() * turn.angle() / dt;
    const Eigen::Matrix3d r = a[i].linear();
    const Eigen::Matrix3d inertia = r * link.inertia_diag_kg_m2.asDiagonal() * r.transpose();
    t += 0.5 * link.mass_kg * v.squaredNorm() + 0.5 * w.dot(inertia * w);
  }
  return t;
}

TEST(JointTorque, HoldingTorquesAreTheSlopeOfThePotentialEnergy) {
  const kr210::control::detail::JointTorques torques(robot());
  for (const JointVector& q :
       {JointVector(0, 0, 0, 0, 0, 0), JointVector(0.4, 0.9, -0.6, 0.3, 0.5, 0),
        JointVector(-0.7, 1.2, -1.0, -0.5, -0.8, 1.0)}) {
    kr210::motion::Trajectory rest;
    const auto& limits = robot().model.limits;
    kr210::motion::JointState start;
    start.q = q;
    ASSERT_EQ(kr210::motion::plan_ptp(limits, start, q, 1.0, rest), kr210::motion::PlanStatus::ok);
    const JointVector tau = torques.at(rest, 0.0);
    for (int j = 0; j < 6; ++j) {
      constexpr double h = 1e-6;
      JointVector qp = q;
      JointVector qm = q;
      qp[j] += h;
      qm[j] -= h;
      const double slope = (potential(qp) - potential(qm)) / (2 * h);
      EXPECT_NEAR(tau[j], slope, 1e-3 * std::max(1.0, std::abs(slope)))
          << "joint " << j + 1 << " at " << q.transpose();
    }
  }
  // Stretched out, joint 2 holds hundreds of N m (the planner's budget is about this).
  kr210::motion::Trajectory rest;
  kr210::motion::JointState start;
  start.q = JointVector(0, 1.2, -0.6, 0, 0, 0);
  ASSERT_EQ(kr210::motion::plan_ptp(robot().model.limits, start, start.q, 1.0, rest),
            kr210::motion::PlanStatus::ok);
  EXPECT_GT(std::abs(torques.at(rest, 0.0)[1]), 500.0);
}

TEST(JointTorque, APayloadAddsItsWeightsSlope) {
  // 50 kg 0.3 m beyond the flange and 0.1 m to its side: the holding torques grow by the slope of
  // the load's own potential energy m g z(q), z from the URDF chain.
  kr210::config::Payload load;
  load.mass_kg = 50.0;
  load.cog_m = Eigen::Vector3d(0.3, 0.1, 0.0);
  load.inertia_diag_kg_m2 = Eigen::Vector3d(0.5, 0.8, 0.8);
  const auto load_potential = [&load](const JointVector& q) {
    std::array<kr210::kinematics::Pose, 8> frames;
    kr210::config::urdf_link_frames(robot(), q, frames);
    return load.mass_kg * kG * (frames[6] * load.cog_m).z();
  };
  kr210::control::detail::JointTorques bare(robot());
  kr210::control::detail::JointTorques loaded(robot());
  loaded.set_payload(load);
  for (const JointVector& q :
       {JointVector(0.4, 0.9, -0.6, 0.3, 0.5, 0), JointVector(-0.7, 1.2, -1.0, -0.5, -0.8, 1.0)}) {
    kr210::motion::Trajectory rest;
    kr210::motion::JointState start;
    start.q = q;
    ASSERT_EQ(kr210::motion::plan_ptp(robot().model.limits, start, q, 1.0, rest),
              kr210::motion::PlanStatus::ok);
    const JointVector extra = loaded.at(rest, 0.0) - bare.at(rest, 0.0);
    for (int j = 0; j < 6; ++j) {
      constexpr double h = 1e-6;
      JointVector qp = q;
      JointVector qm = q;
      qp[j] += h;
      qm[j] -= h;
      const double slope = (load_potential(qp) - load_potential(qm)) / (2 * h);
      EXPECT_NEAR(extra[j], slope, 1e-3 * std::max(1.0, std::abs(slope)))
          << "joint " << j + 1 << " at " << q.transpose();
    }
    EXPECT_GT(std::abs(extra[1]), 100.0);  // joint 2 feels 50 kg at arm's length
  }
  // Removed again: the bare torques.
  loaded.set_payload({});
  kr210::motion::Trajectory rest;
  kr210::motion::JointState start;
  start.q = JointVector(0.4, 0.9, -0.6, 0.3, 0.5, 0);
  ASSERT_EQ(kr210::motion::plan_ptp(robot().model.limits, start, start.q, 1.0, rest),
            kr210::motion::PlanStatus::ok);
  EXPECT_EQ(loaded.at(rest, 0.0), bare.at(rest, 0.0));
}

TEST(JointTorque, PowerOfTheTorquesIsTheRateOfTheEnergy) {
  const kr210::control::detail::JointTorques torques(robot());
  kr210::motion::JointState start;
  start.q = JointVector(-0.5, 0.2, 0.1, 0.3, -0.4, 0.2);
  const JointVector target(0.9, 1.0, -0.8, -0.6, 0.7, -1.0);
  kr210::motion::Trajectory move;
  ASSERT_EQ(kr210::motion::plan_ptp(robot().model.limits, start, target, 1.0, move),
            kr210::motion::PlanStatus::ok);
  int checked = 0;
  double largest = 0.0;
  for (double t = 0.1; t < move.duration_s() - 0.1; t += 0.137) {
    constexpr double dt = 1e-4;
    kr210::motion::JointState s;
    kr210::motion::JointState sm;
    kr210::motion::JointState sp;
    kr210::motion::JointState spp;
    move.sample(t, s);
    move.sample(t - dt, sm);
    move.sample(t + dt, sp);
    move.sample(t + 2 * dt, spp);
    kr210::motion::JointState smm;
    move.sample(t - 2 * dt, smm);
    const double e_before = kinetic(smm.q, sm.q, dt) + potential(0.5 * (smm.q + sm.q));
    const double e_after = kinetic(sp.q, spp.q, dt) + potential(0.5 * (sp.q + spp.q));
    const double rate = (e_after - e_before) / (3 * dt);
    const double power = torques.at(move, t).dot(s.qd);
    EXPECT_NEAR(power, rate, 0.01 * std::abs(rate) + 5.0) << "t " << t;
    largest = std::max(largest, std::abs(power));
    ++checked;
  }
  EXPECT_GT(checked, 5);
  std::printf("power balance at %d samples, up to %.0f W\n", checked, largest);
  EXPECT_GT(largest, 200.0);  // a fast move: the check is not of a near-zero power
}

}  // namespace
