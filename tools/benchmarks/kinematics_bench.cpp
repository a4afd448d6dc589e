// Kinematics speed: FK, IK with every solution (limit checks and 2pi copies included), IK plus
// nearest-solution selection, Jacobian. Goals on the 2-core machine: FK <= 100 ns, IK all
// solutions <= 1 us median. Inputs cycle through 1024 seeded random in-limit configurations so
// the branch predictor does not learn one pose. The IK benchmarks solve with one
// InverseKinematics kept across calls, as the controller does; BM_KinematicsIkAllFromModel is
// the free function, which sets one up from the model on every call.
#include "kr210/kinematics/kinematics.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <vector>

namespace {

using namespace kr210::kinematics;

constexpr std::size_t kSamples = 1024;

// Besides Google Benchmark's mean, median and stddev over the repetitions: the fastest one. On a
// shared VM whose speed swings within seconds, it is the closest to the code's own cost; the
// goals are for the median.
double fastest(const std::vector<double>& repetitions) {
  return *std::min_element(repetitions.begin(), repetitions.end());
}

const RobotModel& model() {
  static const RobotModel m = kr210_defaults();
  return m;
}

const std::vector<JointVector>& configurations() {
  static const std::vector<JointVector> qs = [] {
    std::mt19937_64 rng(1234);
    std::vector<JointVector> out;
    for (std::size_t n = 0; n < kSamples; ++n) {
      JointVector q;
      for (int i = 0; i < kNumJoints; ++i) {
        std::uniform_real_distribution<double> d(model().limits.lower_rad[i],
                                                 model().limits.upper_rad[i]);
        q[i] = d(rng);
      }
      out.push_back(q);
    }
    return out;
  }();
  return qs;
}

const std::vector<Pose>& poses() {
  static const std::vector<Pose> ps = [] {
    std::vector<Pose> out;
    for (const JointVector& q : configurations()) {
      out.push_back(forward(model(), q));
    }
    return out;
  }();
  return ps;
}

void BM_KinematicsFk(benchmark::State& state) {
  const auto& qs = configurations();
  std::size_t i = 0;
  for (auto _ : state) {
    Pose p = forward(model(), qs[i++ % kSamples]);
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_KinematicsFk)->ComputeStatistics("min", fastest);

void BM_KinematicsFkAllFrames(benchmark::State& state) {
  const auto& qs = configurations();
  LinkFrames frames;
  std::size_t i = 0;
  for (auto _ : state) {
    forward_all(model(), qs[i++ % kSamples], frames);
    benchmark::DoNotOptimize(frames);
  }
}
BENCHMARK(BM_KinematicsFkAllFrames)->ComputeStatistics("min", fastest);

void BM_KinematicsIkAll(benchmark::State& state) {
  const auto& ps = poses();
  const InverseKinematics ik(model());
  IkResult result;
  const JointVector seed = JointVector::Zero();
  std::size_t i = 0;
  for (auto _ : state) {
    IkStatus s = ik.solve(ps[i++ % kSamples], seed, result);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(BM_KinematicsIkAll)->ComputeStatistics("min", fastest);

void BM_KinematicsIkAllFromModel(benchmark::State& state) {
  const auto& ps = poses();
  IkResult result;
  const JointVector seed = JointVector::Zero();
  std::size_t i = 0;
  for (auto _ : state) {
    IkStatus s = inverse(model(), ps[i++ % kSamples], seed, result);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(BM_KinematicsIkAllFromModel)->ComputeStatistics("min", fastest);

void BM_KinematicsIkSelect(benchmark::State& state) {
  const auto& ps = poses();
  const auto& qs = configurations();
  const InverseKinematics ik(model());
  IkResult result;
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % kSamples;
    // Seed: the configuration that made the pose, as in tracking a path.
    IkStatus s = ik.solve(ps[k], qs[k], result);
    auto best = select_nearest(model(), result, qs[k]);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(best);
  }
}
BENCHMARK(BM_KinematicsIkSelect)->ComputeStatistics("min", fastest);

void BM_KinematicsJacobian(benchmark::State& state) {
  const auto& qs = configurations();
  std::size_t i = 0;
  for (auto _ : state) {
    Jacobian j = jacobian(model(), qs[i++ % kSamples]);
    benchmark::DoNotOptimize(j);
  }
}
BENCHMARK(BM_KinematicsJacobian)->ComputeStatistics("min", fastest);

}  // namespace
