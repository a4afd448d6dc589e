// The controller configuration file and its strict loader.
#include "kr210/config/controller.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include <string>

namespace kr210::config {
namespace {

// The loader's error for `text`, or "" if it loaded.
ConfigError error_of(const std::string& text) {
  try {
    (void)load_controller_from_string(text, "test.yaml");
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return ConfigError("", "", 0, 0, "", "");
}

TEST(ControllerConfig, ShippedFileLoadsWithTheDocumentedValues) {
  const ControllerConfig c = load_controller(default_controller_path());
  EXPECT_EQ(c.backend, "sim");
  EXPECT_DOUBLE_EQ(c.rate_hz, 1000.0);
  EXPECT_EQ(c.period_ns(), 1'000'000);
  EXPECT_TRUE(c.realtime.lock_memory);
  EXPECT_EQ(c.realtime.fifo_priority, 80);
  EXPECT_EQ(c.realtime.cpu, -1);
  EXPECT_EQ(c.overrun.max_consecutive, 50);
  EXPECT_DOUBLE_EQ(c.safety.following_error_rad, 0.05);
  EXPECT_EQ(c.safety.feedback_timeout_cycles, 10);
  EXPECT_EQ(c.telemetry.path, "telemetry.csv");
  EXPECT_EQ(c.telemetry.ring_capacity, 16384);
}

TEST(ControllerConfig, ShippedFileEqualsTheStructDefaults) {
  const ControllerConfig file = load_controller(default_controller_path());
  const ControllerConfig defaults;
  EXPECT_EQ(file.backend, defaults.backend);
  EXPECT_EQ(file.rate_hz, defaults.rate_hz);
  EXPECT_EQ(file.realtime.prefault_stack_bytes, defaults.realtime.prefault_stack_bytes);
  EXPECT_EQ(file.safety.position_margin_rad, defaults.safety.position_margin_rad);
  EXPECT_EQ(file.safety.velocity_factor, defaults.safety.velocity_factor);
  EXPECT_EQ(file.safety.acceleration_factor, defaults.safety.acceleration_factor);
  EXPECT_EQ(file.stats.histogram_max_us, defaults.stats.histogram_max_us);
}

TEST(ControllerConfig, EmptyFileGivesDefaultsAndValuesOverride) {
  EXPECT_DOUBLE_EQ(load_controller_from_string("", "empty.yaml").rate_hz, 1000.0);
  const ControllerConfig c = load_controller_from_string(
      "backend: loopback\nrate_hz: 250\nrealtime: {fifo_priority: 0, cpu: 1}\n"
      "safety: {following_error_rad: 0.2}\ntelemetry: {ring_capacity: 64}\n",
      "t.yaml");
  EXPECT_EQ(c.backend, "loopback");
  EXPECT_DOUBLE_EQ(c.period_s(), 0.004);
  EXPECT_EQ(c.realtime.fifo_priority, 0);
  EXPECT_EQ(c.realtime.cpu, 1);
  EXPECT_DOUBLE_EQ(c.safety.following_error_rad, 0.2);
  EXPECT_EQ(c.telemetry.ring_capacity, 64);
}

// telemetry.enabled and telemetry.path were overridden by every command (issue 31, item 7): a
// user who edited them got no file and no word. They are refused, naming --telemetry.
TEST(ControllerConfig, TelemetryEnabledAndPathAreRefusedNamingTheOption) {
  for (const char* text : {"telemetry: {enabled: true}\n", "telemetry: {path: /tmp/x.csv}\n",
                           "telemetry:\n  ring_capacity: 64\n  enabled: false\n"}) {
    const ConfigError e = error_of(text);
    EXPECT_EQ(e.key_path().rfind("telemetry.", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("--telemetry FILE"), std::string::npos) << e.what();
  }
}

// ring_capacity: 4194304 allocated 1.69 GB with telemetry off (issue 31, item 12): bounded now.
TEST(ControllerConfig, TelemetryRingCapacityIsBounded) {
  EXPECT_EQ(load_controller_from_string("telemetry: {ring_capacity: 262144}\n", "t.yaml")
                .telemetry.ring_capacity,
            262144);
  EXPECT_EQ(error_of("telemetry: {ring_capacity: 4194304}\n").key_path(),
            "telemetry.ring_capacity");
}

TEST(ControllerConfig, UnknownKeyNamesFileLineColumnAndTheNearestKey) {
  const ConfigError e = error_of("rate_hz: 500\nsafety:\n  folowing_error_rad: 0.1\n");
  EXPECT_EQ(e.file(), "test.yaml");
  EXPECT_EQ(e.line(), 3);
  EXPECT_GT(e.column(), 0);
  EXPECT_NE(std::string(e.what()).find("following_error_rad"), std::string::npos) << e.what();
}

TEST(ControllerConfig, OutOfRangeRateIsRejectedWithTheRange) {
  const ConfigError e = error_of("backend: can\nrate_hz: 50\n");
  EXPECT_EQ(e.key_path(), "rate_hz");
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("100"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("4000"), std::string::npos) << e.what();
  EXPECT_EQ(error_of("rate_hz: 4001\n").key_path(), "rate_hz");
}

TEST(ControllerConfig, WrongTypesAndChoicesAreRejected) {
  EXPECT_EQ(error_of("rate_hz: fast\n").key_path(), "rate_hz");
  EXPECT_EQ(error_of("backend: ethercat\n").key_path(), "backend");
  EXPECT_EQ(error_of("realtime: {lock_memory: maybe}\n").key_path(), "realtime.lock_memory");
  EXPECT_EQ(error_of("realtime: {fifo_priority: 120}\n").key_path(), "realtime.fifo_priority");
  EXPECT_EQ(error_of("realtime: {cpu: -2}\n").key_path(), "realtime.cpu");
  EXPECT_EQ(error_of("overrun: {max_consecutive: 0}\n").key_path(), "overrun.max_consecutive");
  EXPECT_EQ(error_of("safety: {feedback_timeout_cycles: 0}\n").key_path(),
            "safety.feedback_timeout_cycles");
  EXPECT_EQ(error_of("safety: 3\n").key_path(), "safety");
  EXPECT_EQ(error_of("telemetry: {ring_capacity: 1000}\n").key_path(), "telemetry.ring_capacity");
}

}  // namespace
}  // namespace kr210::config
