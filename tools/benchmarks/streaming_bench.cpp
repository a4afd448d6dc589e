// The real-time plane on the control cycle: the tracker's per-cycle replan, the datagram decoder,
// and whole Controller cycles (stepped clock, loopback machine) with the StreamHook following a
// Cartesian circle streamed at 250 Hz into a 1 kHz loop, beside the same loop without the plane.
// The cycle benchmarks report the controller's own compute-time percentiles (p50/p99/max [us])
// as counters: the p99 goal with the plane active is <= 20 us on a quiet run.
#include "kr210/control/controller.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/streaming/streaming.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

namespace {

namespace ks = kr210::streaming;
namespace kc = kr210::control;
using kr210::kinematics::JointVector;

JointVector home() {
  JointVector q;
  q << 0.0, 0.2, -0.2, 0.0, 0.5, 0.0;
  return q;
}

kr210::config::RobotConfig robot() {
  kr210::config::RobotConfig r;
  r.model = kr210::kinematics::kr210_defaults();
  return r;
}

void BM_TrackerStepFollowing(benchmark::State& state) {
  ks::Tracker t;
  t.set_limits(kr210::kinematics::kr210_defaults().limits, 1.0);
  t.reset({});
  int i = 0;
  for (auto _ : state) {
    const double time = 1e-3 * i++;
    JointVector r, rv;
    for (int j = 0; j < 6; ++j) {
      r[j] = 0.3 * std::sin(1.5 * time + j);
      rv[j] = 0.45 * std::cos(1.5 * time + j);
    }
    benchmark::DoNotOptimize(t.step(r, rv, 1e-3));
  }
}
BENCHMARK(BM_TrackerStepFollowing);

void BM_TrackerStepLargeCorrection(benchmark::State& state) {
  ks::Tracker t;
  t.set_limits(kr210::kinematics::kr210_defaults().limits, 1.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(-1.0, 1.0);
  for (auto _ : state) {
    state.PauseTiming();
    kr210::motion::JointState s;
    JointVector target;
    for (int j = 0; j < 6; ++j) {
      s.q[j] = pos(rng);
      s.qd[j] = 0.5 * pos(rng);
      target[j] = pos(rng);
    }
    t.reset(s);
    state.ResumeTiming();
    benchmark::DoNotOptimize(t.step(target, JointVector::Zero(), 1e-3));
  }
}
BENCHMARK(BM_TrackerStepLargeCorrection);

void BM_DecodeTarget(benchmark::State& state) {
  ks::Target t;
  t.type = ks::TargetType::cartesian;
  t.value = {2.0, 0.1, 1.9, 0.0, 0.0, 0.0};
  std::array<std::uint8_t, ks::kTargetSize> b{};
  ks::encode_target(t, b);
  ks::Target out;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ks::decode_target(b, out));
  }
}
BENCHMARK(BM_DecodeTarget);

// Whole cycles; `with_plane` streams a circle (r = 0.1 m, 4 s) at 250 Hz into the 1 kHz loop.
void run_loop(benchmark::State& state, bool with_plane) {
  const auto r = robot();
  kr210::config::ControllerConfig cfg;
  cfg.telemetry.enabled = false;  // the record is still built; the writer thread is not timed
  kr210::hal::LoopbackHardware hw(home());
  kc::Controller controller(r, cfg, hw);
  ks::StreamHook hook(r.model, {});
  if (with_plane) {
    controller.set_cycle_hook(&hook);
  }
  controller.configure();
  controller.activate();
  const kr210::kinematics::Pose centre = kr210::kinematics::forward(r.model, home());
  std::uint64_t cycle = 0;
  std::uint32_t sequence = 0;
  for (auto _ : state) {
    if (with_plane && cycle % 4 == 0) {
      const double t = 1e-3 * static_cast<double>(cycle);
      ks::TargetSample s;
      s.target.type = ks::TargetType::cartesian;
      s.target.sequence = ++sequence;
      s.target.sender_time_ns = cycle * 1000000u + 1;
      const double w = 2.0 * M_PI / 4.0;
      const Eigen::Vector3d p = centre.translation() + Eigen::Vector3d(0.0, 0.1 * std::sin(w * t),
                                                                       0.1 * (std::cos(w * t) - 1));
      const Eigen::Vector3d rpy = kr210::kinematics::rpy_from_rotation(centre.linear());
      s.target.value = {p.x(), p.y(), p.z(), rpy.x(), rpy.y(), rpy.z()};
      (void)hook.offer(s);
    }
    controller.step();
    ++cycle;
  }
  const kc::StatsReport stats = controller.statistics();
  state.counters["p50_us"] = stats.compute.p50_us;
  state.counters["p99_us"] = stats.compute.p99_us;
  state.counters["max_us"] = stats.compute.max_us;
  if (with_plane && controller.status().motion != kc::MotionMode::streaming) {
    state.SkipWithError("the plane is not streaming");
  }
}

void BM_LoopCycleQuiet(benchmark::State& state) {
  run_loop(state, false);
}
void BM_LoopCycleWithRealtimePlane(benchmark::State& state) {
  run_loop(state, true);
}
// Alternating, so that a noisy neighbour hits both alike.
BENCHMARK(BM_LoopCycleQuiet)->Iterations(20000)->Repetitions(3);
BENCHMARK(BM_LoopCycleWithRealtimePlane)->Iterations(20000)->Repetitions(3);

}  // namespace
