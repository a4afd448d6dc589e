#pragma once
/// Per-cycle telemetry: the record the control thread fills each cycle, and the writer that
/// drains the records on a non-real-time thread into a CSV file (the column contract below is
/// shared with the simulator task, the plots and the viewer: append columns, never rename).
///
/// The control thread only copies a record into an SPSC ring (try_push, no allocation, no I/O);
/// the writer thread formats and writes. The ring is sized so the writer never falls behind in
/// normal runs; if it ever did, the control thread counts the dropped records.

#include "kr210/control/spsc_ring.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>

namespace kr210::control {

/// One control cycle, in the order of the CSV columns.
struct TelemetryRecord {
  double t_s = 0.0;
  std::uint64_t cycle = 0;
  std::uint8_t phase = 0;   ///< control::Phase id
  std::uint8_t safety = 0;  ///< 0 ok, 1 stopping, 2 fault
  std::array<double, 6> q_cmd{}, qd_cmd{}, qdd_cmd{}, q{}, qd{}, follow_err{};
  double gripper_opening_m = 0.0;
  bool gripper_holding = false;
  std::array<double, 7> obj{};  ///< x y z qx qy qz qw (zeros where the backend has none)
  double wakeup_latency_us = 0.0;
  double compute_us = 0.0;
  bool overrun = false;
};

/// The CSV header row (no newline).
[[nodiscard]] std::string telemetry_csv_header();
/// Formats one record as a CSV row with a trailing newline into `buffer`; returns the length
/// (0 if it did not fit). Allocation free.
std::size_t format_telemetry_row(const TelemetryRecord& record, char* buffer,
                                 std::size_t size) noexcept;

/// Drains a ring of records into a CSV file on its own thread.
class TelemetryWriter {
 public:
  /// Opens (truncates) `path` and writes the header; throws std::runtime_error naming the path if
  /// it cannot. Starts the writer thread.
  TelemetryWriter(const std::string& path, SpscRing<TelemetryRecord>& ring);
  TelemetryWriter(const TelemetryWriter&) = delete;
  TelemetryWriter& operator=(const TelemetryWriter&) = delete;
  /// Calls finish().
  ~TelemetryWriter();

  /// Writes everything still in the ring, stops the thread and closes the file. Call after the
  /// producer has stopped pushing. Idempotent.
  void finish();

  /// Rows that reached the file (flushed without error); rows after a write error never count.
  [[nodiscard]] std::uint64_t rows_written() const noexcept { return rows_.load(); }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  /// A write, flush or close of the file failed (e.g. ENOSPC); the rest of the run is not
  /// written. Any thread.
  [[nodiscard]] bool failed() const noexcept { return failed_.load(std::memory_order_acquire); }
  /// What failed, naming the path and the errno text; empty while nothing failed. Read it after
  /// finish() (or once failed() is true).
  [[nodiscard]] std::string error() const { return failed() ? error_ : std::string(); }

 private:
  static constexpr std::uint64_t kRowsPerFlush = 256;
  void run();
  bool drain();
  void flush_pending();
  void note_error();

  std::string path_;
  SpscRing<TelemetryRecord>& ring_;
  std::FILE* file_ = nullptr;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> rows_{0};
  std::uint64_t pending_rows_ = 0;  ///< written to the stdio buffer, not yet flushed
  std::atomic<bool> failed_{false};
  std::string error_;  ///< set once, before failed_ is stored
  std::thread thread_;
};

}  // namespace kr210::control
