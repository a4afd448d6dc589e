// Costs on the control cycle: one whole Controller cycle (stepped clock, loopback machine, PTP
// sampling, safety checks, telemetry record) with and without the IK workload of `kr210ctl
// jitter`; a jogging cycle side by side with and without the jog's predictive scene check (issue
// 26: two collision queries of the braking path every cycle); and the parts: the command check
// (which plans a stop each cycle), the state check, the SPSC ring and the histogram.
#include "kr210/config/paths.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/control/safety.hpp"
#include "kr210/control/spsc_ring.hpp"
#include "kr210/control/stats.hpp"
#include "kr210/control/telemetry.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/server/jog.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

namespace {

namespace kc = kr210::control;
using kr210::kinematics::JointVector;

kr210::config::RobotConfig robot() {
  kr210::config::RobotConfig r;
  r.model = kr210::kinematics::kr210_defaults();
  return r;
}

// The IK workload of `kr210ctl jitter`: a target circling around a fixed pose.
class MovingTargetIk final : public kc::CycleHook {
 public:
  explicit MovingTargetIk(const kr210::kinematics::RobotModel& model)
      : model_(model), solver_(model) {
    JointVector q;
    q << 0.3, 0.2, -0.3, 0.4, 0.6, 0.2;
    centre_ = kr210::kinematics::forward(model_, q);
  }
  void on_cycle(double t_s, const kr210::hal::JointState&, kc::JointState& sp) noexcept override {
    kr210::kinematics::Pose target = centre_;
    target.translation() +=
        Eigen::Vector3d(0.05 * std::cos(2 * M_PI * t_s), 0.05 * std::sin(2 * M_PI * t_s), 0.0);
    if (solver_.solve(target, sp.q, result_) == kr210::kinematics::IkStatus::ok) {
      benchmark::DoNotOptimize(kr210::kinematics::select_nearest(model_, result_, sp.q));
    }
  }

 private:
  const kr210::kinematics::RobotModel& model_;
  const kr210::kinematics::InverseKinematics solver_;
  kr210::kinematics::Pose centre_;
  kr210::kinematics::IkResult result_{};
};

void run_cycles(benchmark::State& state, bool with_ik) {
  const auto r = robot();
  kr210::config::ControllerConfig cfg;
  cfg.telemetry.enabled = false;  // the record is still built; the writer thread is not timed
  kr210::hal::LoopbackHardware hw;
  kc::Controller controller(r, cfg, hw);
  MovingTargetIk ik(r.model);
  if (with_ik) {
    controller.set_cycle_hook(&ik);
  }
  controller.configure();
  controller.activate();
  JointVector a = JointVector::Zero();
  JointVector b;
  b << 0.6, 0.4, 0.1, 0.8, -0.5, 1.0;
  bool forward = true;
  for (auto _ : state) {
    const kc::ControllerStatus s = controller.status();
    if (s.at_rest() && s.last_finished_id == s.motion_id) {
      state.PauseTiming();
      kc::JointState start;
      start.q = s.q_cmd;
      kc::Trajectory move;
      if (kc::plan_ptp(r.model.limits, start, forward ? b : a, 1.0, move) == kc::PlanStatus::ok) {
        (void)controller.submit(move);
      }
      forward = !forward;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(controller.step());
  }
  const auto stats = controller.statistics();
  state.counters["compute_p99_us"] = stats.compute.p99_us;
  controller.shutdown();
}

void BM_ControllerCycle(benchmark::State& state) {
  run_cycles(state, false);
}
BENCHMARK(BM_ControllerCycle);

void BM_ControllerCycleWithIk(benchmark::State& state) {
  run_cycles(state, true);
}
BENCHMARK(BM_ControllerCycleWithIk);

// Jogging A1 back and forth from home at full jog speed (renewed within the dead-man; the
// direction turns every 2 s), with or without the predictive check of the default scene.
void run_jog_cycles(benchmark::State& state, bool guarded) {
  const auto r = kr210::config::load_robot(kr210::config::default_robot_path());
  const auto scene = kr210::config::load_scene(kr210::config::default_scene_path());
  kr210::config::ControllerConfig cfg;
  cfg.telemetry.enabled = false;
  kr210::hal::LoopbackHardware hw;
  kc::Controller controller(r, cfg, hw);
  kr210::server::JogHook jog(r.model, kr210::server::JogLimits{}, cfg.period_s());
  kr210::server::SceneJogGuard guard(r, scene);
  if (guarded) {
    jog.set_guard(&guard);
  }
  controller.set_cycle_hook(&jog);
  controller.configure();
  controller.activate();
  kr210::server::JogCommand c;
  c.kind = kr210::server::JogCommand::Kind::joint;
  c.axis = 0;
  std::uint64_t n = 0;
  for (auto _ : state) {
    if (n % 100 == 0) {
      c.fraction = (n / 2000) % 2 == 0 ? 1.0 : -1.0;
      (void)jog.command(c);
    }
    ++n;
    benchmark::DoNotOptimize(controller.step());
  }
  const auto stats = controller.statistics();
  state.counters["compute_p99_us"] = stats.compute.p99_us;
  state.counters["compute_max_us"] = stats.compute.max_us;
  state.counters["jog_stops"] = static_cast<double>(jog.stops().count);
  controller.shutdown();
}

void BM_ControllerCycleJog(benchmark::State& state) {
  run_jog_cycles(state, false);
}
BENCHMARK(BM_ControllerCycleJog);

void BM_ControllerCycleJogSceneCheck(benchmark::State& state) {
  run_jog_cycles(state, true);
}
BENCHMARK(BM_ControllerCycleJogSceneCheck);

void BM_SafetyCheckCommandMoving(benchmark::State& state) {
  const auto limits = kr210::kinematics::kr210_defaults().limits;
  kc::SafetySupervisor safety(limits, kr210::config::SafetyConfig{}, 0.001);
  kc::JointState previous;
  previous.qd.setConstant(0.8);
  previous.qdd.setConstant(1.0);
  kc::JointState command = previous;
  command.q += previous.qd * 0.001;
  for (auto _ : state) {
    benchmark::DoNotOptimize(safety.check_command(command, previous, 0.001));
  }
}
BENCHMARK(BM_SafetyCheckCommandMoving);

void BM_SafetyCheckState(benchmark::State& state) {
  const auto limits = kr210::kinematics::kr210_defaults().limits;
  kc::SafetySupervisor safety(limits, kr210::config::SafetyConfig{}, 0.001);
  kr210::hal::JointState s;
  s.drive.fill(kr210::hal::DriveStatus::enabled);
  const JointVector command = JointVector::Zero();
  for (auto _ : state) {
    benchmark::DoNotOptimize(safety.check_state(s, command, std::chrono::nanoseconds(0)));
  }
}
BENCHMARK(BM_SafetyCheckState);

void BM_TelemetryRingPushPop(benchmark::State& state) {
  kc::SpscRing<kc::TelemetryRecord> ring(1024);
  kc::TelemetryRecord r;
  kc::TelemetryRecord out;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ring.try_push(r));
    benchmark::DoNotOptimize(ring.try_pop(out));
  }
}
BENCHMARK(BM_TelemetryRingPushPop);

void BM_HistogramRecord(benchmark::State& state) {
  kc::LatencyHistogram h;
  std::int64_t v = 12345;
  for (auto _ : state) {
    h.record(v);
    v = (v * 1103515245 + 12345) & 0xFFFFF;
  }
}
BENCHMARK(BM_HistogramRecord);

}  // namespace
