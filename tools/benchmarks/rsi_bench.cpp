// The robot as the clock: 10,000 RSI cycles at 4 ms against the emulated KR C4 (run_krc on
// 127.0.0.1, its thread under SCHED_FIFO 90 where granted), the controller paced by the RSI
// backend with the shipped real-time set-up (mlockall, SCHED_FIFO 80) on the thread that answers,
// PTPs back and forth all along. Reported: late replies as the KRC counts them, the PC's missed
// cycles, receive-to-send and cycle interval p50/p99/max. Beside it, the fixed-rate loop
// (loopback backend, clock_nanosleep at 1 kHz, 10,000 cycles) with its compute time.
// Each runs once (40 s and 10 s of wall time).
#include "kr210/config/paths.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/rsi_backend/rsi.hpp"

#include <benchmark/benchmark.h>
#include <pthread.h>

#include <chrono>
#include <future>
#include <thread>

namespace {

namespace kc = kr210::control;
using kr210::kinematics::JointVector;
constexpr std::uint64_t kCycles = 10'000;

kr210::config::RobotConfig robot() {
  kr210::config::RobotConfig r;
  r.model = kr210::kinematics::kr210_defaults();
  return r;
}

kr210::config::ControllerConfig shipped_controller() {
  auto cfg = kr210::config::load_controller(kr210::config::default_controller_path());
  cfg.telemetry.enabled = false;
  return cfg;
}

/// Keeps the arm moving between two poses until `cycles` ran.
void drive(kc::Controller& controller, const kr210::config::RobotConfig& r, std::uint64_t cycles) {
  JointVector a = JointVector::Zero();
  JointVector b;
  b << 0.6, 0.4, -0.3, 0.8, -0.5, 1.0;
  bool forward = true;
  while (controller.status().cycle < cycles && !controller.status().fault.latched()) {
    const kc::ControllerStatus s = controller.status();
    if (s.at_rest() && s.last_finished_id == s.motion_id) {
      kc::JointState start;
      start.q = s.q_cmd;
      kc::Trajectory move;
      if (kc::plan_ptp(r.model.limits, start, forward ? b : a, 0.5, move) == kc::PlanStatus::ok) {
        (void)controller.submit(move);
      }
      forward = !forward;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void report(benchmark::State& state, const kc::StatsReport& stats) {
  state.counters["cycles"] = static_cast<double>(stats.cycles);
  state.counters["overruns"] = static_cast<double>(stats.overruns);
  state.counters["compute_p50_us"] = stats.compute.p50_us;
  state.counters["compute_p99_us"] = stats.compute.p99_us;
  state.counters["compute_max_us"] = stats.compute.max_us;
}

void BM_RsiPacedLoop4ms(benchmark::State& state) {
  const auto r = robot();
  for (auto _ : state) {
    kr210::config::RsiConfig rsi;
    rsi.listen_address = "127.0.0.1";
    rsi.listen_port = 0;
    rsi.cycle_ms = 4;
    auto cfg = shipped_controller();
    cfg.rate_hz = 250.0;
    kr210::rsi::RsiHardware hw(rsi);
    kc::Controller controller(r, cfg, hw);
    controller.configure();
    kr210::rsi::KrcRunOptions run;
    run.target_port = hw.bound_port();
    std::atomic<bool> quit{false};
    auto krc = std::async(std::launch::async, [&] {
      sched_param p{};
      p.sched_priority = 90;
      (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
      return kr210::rsi::run_krc(run, quit);
    });
    controller.activate();
    controller.start_realtime();
    drive(controller, r, kCycles);
    const kc::StatsReport stats = controller.statistics();
    const kr210::rsi::RsiCounters pc = hw.counters();
    controller.shutdown(10.0);
    if (krc.wait_for(std::chrono::seconds(2)) != std::future_status::ready) {
      quit.store(true);
    }
    const kr210::rsi::KrcModel model = krc.get();
    report(state, stats);
    state.counters["krc_late"] = static_cast<double>(model.counters().late);
    state.counters["krc_ipoc_mismatch"] = static_cast<double>(model.counters().ipoc_mismatch);
    state.counters["pc_missed"] = static_cast<double>(pc.missed);
    state.counters["pc_late"] = static_cast<double>(pc.late);
    state.counters["r2s_p50_us"] = stats.receive_to_send.p50_us;
    state.counters["r2s_p99_us"] = stats.receive_to_send.p99_us;
    state.counters["r2s_max_us"] = stats.receive_to_send.max_us;
    state.counters["interval_p50_us"] = stats.interval.p50_us;
    state.counters["interval_p99_us"] = stats.interval.p99_us;
    state.counters["interval_max_us"] = stats.interval.max_us;
    const auto granted = controller.realtime_granted();
    state.counters["fifo_granted"] = granted.policy == SCHED_FIFO ? 1 : 0;
  }
}
BENCHMARK(BM_RsiPacedLoop4ms)
    ->Iterations(1)
    ->Repetitions(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

void BM_FixedRateLoop1kHz(benchmark::State& state) {
  const auto r = robot();
  for (auto _ : state) {
    auto cfg = shipped_controller();
    kr210::hal::LoopbackHardware hw;
    kc::Controller controller(r, cfg, hw);
    controller.configure();
    controller.activate();
    controller.start_realtime();
    drive(controller, r, kCycles);
    const kc::StatsReport stats = controller.statistics();
    controller.shutdown(10.0);
    report(state, stats);
    state.counters["wakeup_p99_us"] = stats.wakeup.p99_us;
    state.counters["wakeup_max_us"] = stats.wakeup.max_us;
  }
}
BENCHMARK(BM_FixedRateLoop1kHz)
    ->Iterations(1)
    ->Repetitions(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace
