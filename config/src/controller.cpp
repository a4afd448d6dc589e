#include "kr210/config/controller.hpp"
#include "kr210/config/paths.hpp"

#include "kr210/config/yaml_reader.hpp"

namespace kr210::config {
namespace {

constexpr std::int64_t kMaxPrefaultStackBytes = 1024 * 1024;

void read_realtime(const YamlNode& node, RealtimeConfig& out) {
  node.expect_keys({"lock_memory", "fifo_priority", "cpu", "prefault_stack_bytes"});
  if (auto v = node.get("lock_memory"))
    out.lock_memory = v->as_bool();
  if (auto v = node.get("fifo_priority"))
    out.fifo_priority = static_cast<int>(v->as_int(0, 99));
  if (auto v = node.get("cpu"))
    out.cpu = static_cast<int>(v->as_int(-1, 1023));
  if (auto v = node.get("prefault_stack_bytes")) {
    // Touched by alloca on the control thread, whose stack is the default one (8 MiB from
    // RLIMIT_STACK, 2 MiB where that is unlimited): 8 MiB crashed there with the drives enabled.
    // 1 MiB leaves room on the smallest of them for the frames around it.
    const std::int64_t bytes = v->as_int();
    if (bytes < 0 || bytes > kMaxPrefaultStackBytes) {
      v->fail(v->text(),
              "an integer in [0, 1048576] (1 MiB: it is touched on the control "
              "thread's own stack, which is 2 to 8 MiB)");
    }
    out.prefault_stack_bytes = bytes;
  }
}

void read_overrun(const YamlNode& node, OverrunConfig& out) {
  node.expect_keys({"max_consecutive"});
  if (auto v = node.get("max_consecutive")) {
    out.max_consecutive = static_cast<int>(v->as_int(1, 1'000'000));
  }
}

void read_safety(const YamlNode& node, SafetyConfig& out) {
  node.expect_keys({"following_error_rad", "feedback_timeout_cycles", "position_margin_rad",
                    "velocity_factor", "acceleration_factor"});
  if (auto v = node.get("following_error_rad"))
    out.following_error_rad = v->as_double(1e-6, 3.2);
  if (auto v = node.get("feedback_timeout_cycles")) {
    out.feedback_timeout_cycles = static_cast<int>(v->as_int(1, 100'000));
  }
  if (auto v = node.get("position_margin_rad"))
    out.position_margin_rad = v->as_double(0.0, 0.1);
  if (auto v = node.get("velocity_factor"))
    out.velocity_factor = v->as_double(1.0, 2.0);
  if (auto v = node.get("acceleration_factor"))
    out.acceleration_factor = v->as_double(1.0, 10.0);
}

void read_telemetry(const YamlNode& node, TelemetryConfig& out) {
  // enabled and path were here once, and every command overrode them: telemetry is written where
  // a command is given --telemetry FILE, and only there. A file that still sets them is told so
  // instead of being silently ignored.
  for (const char* key : {"enabled", "path"}) {
    if (auto v = node.get(key)) {
      v->fail(std::string("telemetry.") + key,
              "no such key: telemetry is written only where a command is given --telemetry FILE "
              "(run, pick-place, jitter, serve); remove the key");
    }
  }
  node.expect_keys({"ring_capacity"});
  if (auto v = node.get("ring_capacity")) {
    const auto capacity = v->as_int(16, kMaxTelemetryRingCapacity);
    if ((capacity & (capacity - 1)) != 0) {
      v->fail(std::to_string(capacity),
              "a power of two between 16 and " + std::to_string(kMaxTelemetryRingCapacity));
    }
    out.ring_capacity = capacity;
  }
}

void read_stats(const YamlNode& node, StatsConfig& out) {
  node.expect_keys({"histogram_max_us", "histogram_bin_us"});
  if (auto v = node.get("histogram_max_us"))
    out.histogram_max_us = v->as_int(10, 10'000'000);
  if (auto v = node.get("histogram_bin_us")) {
    out.histogram_bin_us = v->as_int(1, 1'000'000);
    if (out.histogram_bin_us > out.histogram_max_us) {
      v->fail(std::to_string(out.histogram_bin_us), "a bin no wider than histogram_max_us");
    }
  }
}

// The top-level keys: checked while parsing (a file of unknown keys fails at its first line) and
// again by expect_keys.
constexpr std::string_view kControllerKeys[] = {"backend", "rate_hz",   "realtime", "overrun",
                                                "safety",  "telemetry", "stats"};

ControllerConfig read_controller(const YamlNode& root) {
  ControllerConfig out;
  if (root.is_null()) {
    return out;  // an empty file: every default
  }
  root.expect_keys(kControllerKeys);
  if (auto v = root.get("backend"))
    out.backend = v->as_choice({"sim", "can", "loopback"});
  if (auto v = root.get("rate_hz"))
    out.rate_hz = v->as_double(100.0, 4000.0);
  if (auto v = root.get("realtime"))
    read_realtime(*v, out.realtime);
  if (auto v = root.get("overrun"))
    read_overrun(*v, out.overrun);
  if (auto v = root.get("safety"))
    read_safety(*v, out.safety);
  if (auto v = root.get("telemetry"))
    read_telemetry(*v, out.telemetry);
  if (auto v = root.get("stats"))
    read_stats(*v, out.stats);
  return out;
}

}  // namespace

ControllerConfig load_controller(const std::string& path) {
  return read_controller(YamlNode::load_file(path, kControllerKeys));
}

ControllerConfig load_controller_from_string(const std::string& text, const std::string& name) {
  return read_controller(YamlNode::load_string(text, name, kControllerKeys));
}

std::string default_controller_path() {
  return default_config_dir() + "/controller.yaml";
}

}  // namespace kr210::config
