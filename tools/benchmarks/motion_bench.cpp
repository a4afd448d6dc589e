// Motion planning and sampling costs: 6-axis PTP plan from rest and from a moving state, one
// sample, a stop plan, and a 1 m LIN with all its IK checks.
//
// Goal (issue 16): each of PTP from rest, PTP from moving and sampling at or below Ruckig 0.17's
// time on this machine with the same limits: 2.8 us from rest, 6.3 us moving, 62 ns per sample
// (quiet machine). The labels name it; compare side by side in one process (the machine's speed
// swings up to 2x), never against a figure from another run.
//
// Issue 30, side by side with Ruckig (pantor/ruckig at 53f42b3, built RelWithDebInfo outside the
// repository; same limits and cases as below, one process, 15 alternating rounds, thread CPU
// time, median ours/Ruckig with the range): from rest 0.96 (0.91-1.04), from moving 0.89-0.90
// (0.86-0.97), sample at random times 0.82 (0.78-0.89), sample every 4 ms 0.96 (0.88-1.23).
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/motion/motion.hpp"

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

namespace {

using kr210::motion::JointState;
using kr210::motion::JointVector;
using kr210::motion::Trajectory;

struct PtpCase {
  JointState start;
  JointVector target;
};

std::vector<PtpCase> ptp_cases(bool moving) {
  const auto limits = kr210::kinematics::kr210_defaults().limits;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.1, 0.9);
  std::uniform_real_distribution<double> s(-0.5, 0.5);
  std::vector<PtpCase> cases(256);
  for (auto& c : cases) {
    for (int i = 0; i < 6; ++i) {
      const double span = limits.upper_rad[i] - limits.lower_rad[i];
      c.start.q[i] = limits.lower_rad[i] + span * u(rng);
      c.target[i] = limits.lower_rad[i] + span * u(rng);
      if (moving) {
        c.start.qd[i] = limits.velocity_rad_s[i] * s(rng);
        c.start.qdd[i] = limits.acceleration_rad_s2[i] * s(rng) * 0.5;
      }
    }
  }
  return cases;
}

void BM_PlanPtp6AxisFromRest(benchmark::State& state) {
  const auto limits = kr210::kinematics::kr210_defaults().limits;
  const auto cases = ptp_cases(false);
  Trajectory traj;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& c = cases[k++ % cases.size()];
    benchmark::DoNotOptimize(kr210::motion::plan_ptp(limits, c.start, c.target, 1.0, traj));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PlanPtp6AxisFromRest)->Name("BM_PlanPtp6AxisFromRest/goal:Ruckig_2.8us");

void BM_PlanPtp6AxisFromMotion(benchmark::State& state) {
  const auto limits = kr210::kinematics::kr210_defaults().limits;
  const auto cases = ptp_cases(true);
  Trajectory traj;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& c = cases[k++ % cases.size()];
    benchmark::DoNotOptimize(kr210::motion::plan_ptp(limits, c.start, c.target, 0.8, traj));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PlanPtp6AxisFromMotion)->Name("BM_PlanPtp6AxisFromMotion/goal:Ruckig_6.3us");

void BM_PlanStop(benchmark::State& state) {
  const auto limits = kr210::kinematics::kr210_defaults().limits;
  const auto cases = ptp_cases(true);
  Trajectory traj;
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        kr210::motion::plan_stop(limits, cases[k++ % cases.size()].start, traj));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PlanStop);

void BM_SamplePtpOneCycle(benchmark::State& state) {
  const auto limits = kr210::kinematics::kr210_defaults().limits;
  const auto cases = ptp_cases(false);
  Trajectory traj;
  if (kr210::motion::plan_ptp(limits, cases[0].start, cases[0].target, 1.0, traj) !=
      kr210::motion::PlanStatus::ok) {
    state.SkipWithError("plan failed");
    return;
  }
  JointState s;
  double t = 0.0;
  const double T = traj.duration_s();
  for (auto _ : state) {
    traj.sample(t, s);
    benchmark::DoNotOptimize(s);
    t += 1e-3;
    if (t > T) {
      t = 0.0;
    }
  }
}
BENCHMARK(BM_SamplePtpOneCycle)->Name("BM_SamplePtpOneCycle/goal:Ruckig_62ns");

JointVector lin_start() {
  JointVector q;
  q << 0.2, 0.3, -0.4, 0.3, 0.9, -0.2;
  return q;
}

kr210::motion::Pose lin_target(const kr210::kinematics::RobotModel& model) {
  kr210::motion::Pose target = kr210::kinematics::forward(model, lin_start());
  target.translation() += Eigen::Vector3d(0.3, 0.6, -0.7).normalized();  // 1 m
  return target;
}

void BM_PlanLin1m(benchmark::State& state) {
  const auto model = kr210::kinematics::kr210_defaults();
  const auto target = lin_target(model);
  for (auto _ : state) {
    auto plan = kr210::motion::plan_lin(model, lin_start(), target, 1.0, 1e-3);
    if (plan.status != kr210::motion::PlanStatus::ok) {
      state.SkipWithError(plan.reason.c_str());
      return;
    }
    benchmark::DoNotOptimize(plan);
  }
}
BENCHMARK(BM_PlanLin1m)->Unit(benchmark::kMillisecond);

void BM_SampleLinOneCycle(benchmark::State& state) {
  const auto model = kr210::kinematics::kr210_defaults();
  const auto plan = kr210::motion::plan_lin(model, lin_start(), lin_target(model), 1.0, 1e-3);
  JointState s;
  double t = 0.0;
  const double T = plan.trajectory.duration_s();
  for (auto _ : state) {
    plan.trajectory.sample(t, s);
    benchmark::DoNotOptimize(s);
    t += 0.77e-3;
    if (t > T) {
      t = 0.0;
    }
  }
}
BENCHMARK(BM_SampleLinOneCycle);

}  // namespace
