// The collision checker (collision/): one query of the planner's state validity over the whole
// model (links, gripper, fingers, held object; shelf, bin, floor; self pairs).
//   tools/bench --benchmark_filter=Collision
#include "kr210/collision/collision.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"

#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

namespace {

const kr210::config::RobotConfig& robot() {
  static const auto config = kr210::config::load_robot(kr210::config::default_robot_path());
  return config;
}

const kr210::config::SceneConfig& scene(bool obstacles) {
  static const auto plain = kr210::config::load_scene(kr210::config::default_scene_path());
  static const auto extra =
      kr210::config::load_scene(std::string(KR210_SOURCE_DIR) + "/config/scene_obstacles.yaml");
  return obstacles ? extra : plain;
}

// Poses a planner visits: uniform within the limits, kept where the whole arm is free (a
// colliding pose ends at its first contact and is cheaper), or all of them.
std::vector<kr210::collision::JointVector> poses(kr210::collision::Checker& checker, bool free_only,
                                                 const kr210::collision::Pose* held) {
  std::mt19937 rng(5);
  const auto& limits = robot().model.limits;
  std::vector<kr210::collision::JointVector> out;
  while (out.size() < 1024) {
    kr210::collision::JointVector q;
    for (int j = 0; j < 6; ++j) {
      q[j] = std::uniform_real_distribution<double>(limits.lower_rad[j], limits.upper_rad[j])(rng);
    }
    if (!free_only || checker.is_free(q, 0.1, held, 0.0)) {
      out.push_back(q);
    }
  }
  return out;
}

// range(0): 1 = free poses only, 0 = any pose; range(1): 1 = holding the cylinder;
// range(2): clearance [mm]; range(3): 1 = the obstacle scene.
void BM_CollisionIsFree(benchmark::State& state) {
  const kr210::collision::World world(robot(), scene(state.range(3) != 0));
  kr210::collision::Checker checker(world);
  kr210::collision::Pose held = kr210::collision::Pose::Identity();
  held.translation() = -scene(false).task.grasp_offset_m;
  const kr210::collision::Pose* held_ptr = state.range(1) != 0 ? &held : nullptr;
  const auto qs = poses(checker, state.range(0) != 0, held_ptr);
  const double clearance = 1e-3 * static_cast<double>(state.range(2));
  std::size_t i = 0;
  int free = 0;
  for (auto _ : state) {
    free += checker.is_free(qs[i++ & 1023], 0.1, held_ptr, clearance) ? 1 : 0;
  }
  benchmark::DoNotOptimize(free);
}
BENCHMARK(BM_CollisionIsFree)
    ->ArgNames({"free_only", "held", "clear_mm", "obstacles"})
    ->Args({1, 0, 0, 0})
    ->Args({0, 0, 0, 0})
    ->Args({1, 1, 0, 0})
    ->Args({1, 1, 10, 0})
    ->Args({1, 1, 10, 1});

void BM_CollisionDistance(benchmark::State& state) {
  const kr210::collision::World world(robot(), scene(false));
  kr210::collision::Checker checker(world);
  const auto qs = poses(checker, true, nullptr);
  std::size_t i = 0;
  double sum = 0.0;
  for (auto _ : state) {
    sum += checker.distance(qs[i++ & 1023], 0.1, nullptr).distance_m;
  }
  benchmark::DoNotOptimize(sum);
}
BENCHMARK(BM_CollisionDistance);

}  // namespace
