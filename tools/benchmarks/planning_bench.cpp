// Planning a whole pick-and-place before motion (approach search, OMPL paths, LINs, the full
// clearance check) over the random targets of a campaign: median and max per target.
//   tools/bench --benchmark_filter=Planning
// Goal (issue 17): median <= 50 ms, max <= 500 ms over 200 targets. Thread CPU time, so another
// process on the shared machine does not count; wall time is reported beside it.
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/pick_place.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

namespace {

double thread_cpu_now_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

const kr210::config::RobotConfig& planning_robot() {
  static const auto config = kr210::config::load_robot(kr210::config::default_robot_path());
  return config;
}

const kr210::config::SceneConfig& planning_scene() {
  static const auto config = kr210::config::load_scene(kr210::config::default_scene_path());
  return config;
}

// One iteration plans all `targets` of seed `seed`; counters give the per-target statistics.
void BM_PlanningPickPlaceCampaign(benchmark::State& state) {
  const int count = static_cast<int>(state.range(0));
  const auto seed = static_cast<std::uint32_t>(state.range(1));
  const auto targets = kr210::control::random_shelf_targets(planning_scene(), count, seed);
  std::vector<double> cpu;
  std::vector<double> wall;
  int ok = 0;
  for (auto _ : state) {
    cpu.clear();
    wall.clear();
    ok = 0;
    for (const auto& target : targets) {
      const double c0 = thread_cpu_now_s();
      const auto w0 = std::chrono::steady_clock::now();
      kr210::control::PickPlaceSearch search;
      search.seed = seed;
      const auto plan = kr210::control::plan_pick_place(planning_robot(), planning_scene(), target,
                                                        planning_scene().task.home_joints_rad, 1.0,
                                                        0.001, search);
      wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
      cpu.push_back(thread_cpu_now_s() - c0);
      ok += plan.ok ? 1 : 0;
      benchmark::DoNotOptimize(plan.sequence.size());
    }
  }
  std::sort(cpu.begin(), cpu.end());
  std::sort(wall.begin(), wall.end());
  const auto median = [](const std::vector<double>& v) { return v[v.size() / 2]; };
  state.counters["median_cpu_ms"] = 1e3 * median(cpu);
  state.counters["max_cpu_ms"] = 1e3 * cpu.back();
  state.counters["p90_cpu_ms"] = 1e3 * cpu[cpu.size() * 9 / 10];
  state.counters["median_wall_ms"] = 1e3 * median(wall);
  state.counters["max_wall_ms"] = 1e3 * wall.back();
  state.counters["planned"] = ok;
  state.counters["targets"] = count;
}
BENCHMARK(BM_PlanningPickPlaceCampaign)
    ->Args({200, 1})
    ->Args({200, 11})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// The nine spawn locations, one plan per iteration (the product's default targets).
void BM_PlanningPickPlaceSpawn(benchmark::State& state) {
  const auto& target =
      planning_scene().target.spawn_locations_m[static_cast<std::size_t>(state.range(0))];
  for (auto _ : state) {
    const auto plan =
        kr210::control::plan_pick_place(planning_robot(), planning_scene(), target,
                                        planning_scene().task.home_joints_rad, 1.0, 0.001);
    benchmark::DoNotOptimize(plan.ok);
  }
}
BENCHMARK(BM_PlanningPickPlaceSpawn)->DenseRange(0, 8)->Unit(benchmark::kMillisecond);

}  // namespace
