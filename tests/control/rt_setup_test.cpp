// Real-time set-up: a stack pre-fault larger than the thread's stack is bounded and reported as
// refused, never a SIGSEGV (was: alloca of the whole amount, SIGSEGV with the drives enabled).
#include "kr210/control/rt_setup.hpp"

#include <gtest/gtest.h>

#include <pthread.h>

#include <string>

namespace kr210::control {
namespace {

struct Run {
  config::RealtimeConfig config;
  RtReport report;
};

// Runs apply_realtime_setup on a fresh thread with a 1 MiB stack.
RtReport setup_on_small_stack(std::int64_t prefault_bytes) {
  Run run;
  run.config.lock_memory = false;
  run.config.fifo_priority = 0;
  run.config.cpu = -1;
  run.config.prefault_stack_bytes = prefault_bytes;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, 1 << 20);
  pthread_t thread;
  const int error = pthread_create(
      &thread, &attr,
      [](void* arg) -> void* {
        auto* r = static_cast<Run*>(arg);
        r->report = apply_realtime_setup(r->config);
        return nullptr;
      },
      &run);
  pthread_attr_destroy(&attr);
  EXPECT_EQ(error, 0);
  if (error == 0) {
    pthread_join(thread, nullptr);
  }
  return run.report;
}

const RtStep* prefault_step(const RtReport& report) {
  for (const RtStep& step : report.steps) {
    if (step.name == "prefault stack") {
      return &step;
    }
  }
  return nullptr;
}

TEST(RtSetup, PrefaultLargerThanTheStackIsBoundedAndReported) {
  const RtReport report = setup_on_small_stack(8 << 20);  // 8 MiB on a 1 MiB stack
  const RtStep* step = prefault_step(report);
  ASSERT_NE(step, nullptr);
  EXPECT_TRUE(step->requested);
  EXPECT_FALSE(step->granted) << step->detail;
  EXPECT_NE(step->detail.find("8388608 bytes asked"), std::string::npos) << step->detail;
}

TEST(RtSetup, PrefaultThatFitsIsGranted) {
  const RtReport report = setup_on_small_stack(256 * 1024);
  const RtStep* step = prefault_step(report);
  ASSERT_NE(step, nullptr);
  EXPECT_TRUE(step->granted) << step->detail;
}

}  // namespace
}  // namespace kr210::control
