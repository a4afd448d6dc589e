#include "kr210/control/telemetry.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace kr210::control {

std::string telemetry_csv_header() {
  std::string header = "t_s,cycle,phase,safety";
  const auto group = [&header](const char* name) {
    for (int j = 1; j <= 6; ++j) {
      header += ',';
      header += name;
      header += std::to_string(j);
    }
  };
  group("q_cmd_");
  group("qd_cmd_");
  group("qdd_cmd_");
  group("q_");
  group("qd_");
  group("follow_err_");
  header +=
      ",gripper_opening_m,gripper_holding,obj_x,obj_y,obj_z,obj_qx,obj_qy,obj_qz,obj_qw,"
      "wakeup_latency_us,compute_us,overrun";
  return header;
}

std::size_t format_telemetry_row(const TelemetryRecord& r, char* buffer,
                                 std::size_t size) noexcept {
  std::size_t used = 0;
  bool fits = true;
  const auto put = [&](const char* format, auto value) {
    if (!fits) {
      return;
    }
    const int n = std::snprintf(buffer + used, size - used, format, value);
    if (n < 0 || static_cast<std::size_t>(n) >= size - used) {
      fits = false;
      return;
    }
    used += static_cast<std::size_t>(n);
  };
  put("%.6f", r.t_s);
  put(",%llu", static_cast<unsigned long long>(r.cycle));
  put(",%u", static_cast<unsigned>(r.phase));
  put(",%u", static_cast<unsigned>(r.safety));
  for (const auto* group : {&r.q_cmd, &r.qd_cmd, &r.qdd_cmd, &r.q, &r.qd, &r.follow_err}) {
    for (double v : *group) {
      put(",%.9g", v);
    }
  }
  put(",%.9g", r.gripper_opening_m);
  put(",%d", r.gripper_holding ? 1 : 0);
  for (double v : r.obj) {
    put(",%.9g", v);
  }
  put(",%.3f", r.wakeup_latency_us);
  put(",%.3f", r.compute_us);
  put(",%d\n", r.overrun ? 1 : 0);
  return fits ? used : 0;
}

TelemetryWriter::TelemetryWriter(const std::string& path, SpscRing<TelemetryRecord>& ring)
    : path_(path), ring_(ring) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    throw std::runtime_error("telemetry: cannot open '" + path + "' for writing: " +
                             std::strerror(errno) + " (the --telemetry FILE given)");
  }
  const std::string header = telemetry_csv_header() + "\n";
  if (std::fputs(header.c_str(), file_) < 0) {
    note_error();
  }
  thread_ = std::thread([this] { run(); });
}

TelemetryWriter::~TelemetryWriter() {
  finish();
}

bool TelemetryWriter::drain() {
  TelemetryRecord record;
  char row[2048];
  bool any = false;
  while (ring_.try_pop(record)) {
    any = true;
    if (failed_.load(std::memory_order_relaxed)) {
      continue;  // keep draining so the control thread never sees a full ring
    }
    const std::size_t n = format_telemetry_row(record, row, sizeof row);
    if (std::fwrite(row, 1, n, file_) != n) {
      note_error();
      continue;
    }
    // Buffered rows only count once the buffer reaches the file (see finish()).
    pending_rows_ += 1;
    if (pending_rows_ >= kRowsPerFlush) {
      flush_pending();
    }
  }
  return any;
}

void TelemetryWriter::flush_pending() {
  if (failed_.load(std::memory_order_relaxed)) {
    return;
  }
  if (std::fflush(file_) != 0) {
    note_error();
    return;
  }
  rows_.fetch_add(pending_rows_, std::memory_order_relaxed);
  pending_rows_ = 0;
}

void TelemetryWriter::note_error() {
  if (failed_.load(std::memory_order_relaxed)) {
    return;
  }
  const int code = errno;
  error_ = "telemetry: writing '" + path_ + "' failed: " + std::strerror(code) + " (after " +
           std::to_string(rows_.load()) + " rows reached the file)";
  failed_.store(true, std::memory_order_release);
}

void TelemetryWriter::run() {
  while (!stop_.load(std::memory_order_acquire)) {
    if (!drain()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
}

void TelemetryWriter::finish() {
  if (file_ == nullptr) {
    return;
  }
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) {
    thread_.join();
  }
  drain();  // whatever the producer pushed before it stopped
  flush_pending();
  if (std::fclose(file_) != 0) {
    note_error();
  }
  file_ = nullptr;
}

}  // namespace kr210::control
