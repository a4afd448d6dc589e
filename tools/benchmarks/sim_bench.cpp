// The ODE simulator: the cost of one physics step, and a whole pick-and-place in the stepped
// clock (physics + control loop + motion), with its simulated cycle time and joint-limit check.
// The world has the full collision model (every link, the gripper and the fingers against the
// shelf, bin, floor, object and the checked self pairs); `collisions` counts what it reported.
//   tools/bench --benchmark_filter=Sim
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/pick_place.hpp"
#include "kr210/sim_backend/sim.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <ctime>

namespace {

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

const kr210::config::RobotConfig& robot() {
  static const auto config = kr210::config::load_robot(kr210::config::default_robot_path());
  return config;
}

const kr210::config::SceneConfig& scene() {
  static const auto config = kr210::config::load_scene(kr210::config::default_scene_path());
  return config;
}

// Worst use of the joint limits over a run, commanded and measured (1.0 = at the limit).
class LimitWatch final : public kr210::control::CycleHook {
 public:
  void on_cycle(double /*t_s*/, const kr210::hal::JointState& measured,
                kr210::control::JointState& setpoint) noexcept override {
    const auto& limits = robot().model.limits;
    for (int j = 0; j < 6; ++j) {
      const double v = limits.velocity_rad_s[j];
      cmd_velocity = std::max(cmd_velocity, std::abs(setpoint.qd[j]) / v);
      measured_velocity = std::max(measured_velocity, std::abs(measured.velocity_rad_s[j]) / v);
      const double q = measured.position_rad[j];
      position_violation =
          std::max(position_violation, std::max(limits.lower_rad[j] - q, q - limits.upper_rad[j]));
      const double qc = setpoint.q[j];
      position_violation = std::max(position_violation,
                                    std::max(limits.lower_rad[j] - qc, qc - limits.upper_rad[j]));
    }
  }
  double cmd_velocity = 0.0;
  double measured_velocity = 0.0;
  double position_violation = -1.0;  // > 0: a limit was passed [rad]
};

void BM_SimPhysicsStep(benchmark::State& state) {
  kr210::sim::SimOptions options;
  options.object_position_m = scene().target.spawn_locations_m[1];
  kr210::sim::SimBackend sim(robot(), scene(), options);
  if (!sim.configure().ok || !sim.activate().ok) {
    state.SkipWithError("sim set-up failed");
    return;
  }
  sim.step(200);
  for (auto _ : state) {
    sim.step(1);
  }
}
BENCHMARK(BM_SimPhysicsStep);

// The same step with no cylinder in the world: only the arm's eight driven joints (six hinges,
// two finger sliders, 48 solver rows) and nothing to collide. It is the floor of every physics
// step at the configured solver iterations (issue 5): no pick-and-place runs faster than
// max_x_realtime_cpu (sim seconds per CPU second), whatever the controller and collision cost.
void BM_SimPhysicsStepArmOnly(benchmark::State& state) {
  kr210::sim::SimBackend sim(robot(), scene(), kr210::sim::SimOptions{});
  if (!sim.configure().ok || !sim.activate().ok) {
    state.SkipWithError("sim set-up failed");
    return;
  }
  sim.step(200);
  const double cpu_start = thread_cpu_s();
  for (auto _ : state) {
    sim.step(1);
  }
  const double sim_s = static_cast<double>(state.iterations()) * scene().physics.step_s;
  state.counters["max_x_realtime_cpu"] = sim_s / (thread_cpu_s() - cpu_start);
}
BENCHMARK(BM_SimPhysicsStepArmOnly);

// One whole pick-and-place per iteration, target index from the argument (1-based).
void BM_SimPickPlaceStepped(benchmark::State& state) {
  const auto& target =
      scene().target.spawn_locations_m[static_cast<std::size_t>(state.range(0) - 1)];
  auto controller_config = kr210::config::load_controller(kr210::config::default_controller_path());
  controller_config.telemetry.enabled = false;
  double wall_s = 0.0;
  double cpu_s = 0.0;
  double sim_s = 0.0;
  double cycle_time_s = 0.0;
  double placed = 1.0;
  double cycles = 0.0;
  double collisions = 0.0;
  LimitWatch limits;
  for (auto _ : state) {
    kr210::sim::SimOptions options;
    options.object_position_m = target;
    kr210::sim::SimBackend sim(robot(), scene(), options);
    kr210::control::PickPlaceOptions run;
    run.extra_hook = &limits;
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = thread_cpu_s();
    const auto result =
        kr210::control::run_pick_place(robot(), controller_config, scene(), sim, target, run);
    cpu_s += thread_cpu_s() - cpu_start;
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    sim_s += sim.sim_time_s();
    collisions += static_cast<double>(sim.stats().collision_events);
    cycles += static_cast<double>(result.cycles);
    cycle_time_s = result.cycle_time_s;
    placed = std::min(placed, result.placed ? 1.0 : 0.0);
  }
  state.counters["cycle_time_s"] = cycle_time_s;
  state.counters["placed"] = placed;
  state.counters["collisions"] = collisions;
  state.counters["x_realtime"] = sim_s / wall_s;
  state.counters["us_per_cycle"] = 1e6 * wall_s / cycles;
  // On a shared machine the wall clock counts other people's work; the thread's CPU time not.
  state.counters["x_realtime_cpu"] = sim_s / cpu_s;
  state.counters["cpu_us_per_cycle"] = 1e6 * cpu_s / cycles;
  state.counters["max_cmd_vel_ratio"] = limits.cmd_velocity;
  state.counters["max_meas_vel_ratio"] = limits.measured_velocity;
  state.counters["limit_violation_rad"] = std::max(0.0, limits.position_violation);
}
BENCHMARK(BM_SimPickPlaceStepped)->Arg(5)->Arg(9)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace
