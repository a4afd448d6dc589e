// Telemetry CSV: the column contract and the row format.
#include "kr210/control/telemetry.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

namespace kr210::control {
namespace {

// The contract, written out by hand (plots and the viewer depend on these exact names).
const char* const kContract =
    "t_s,cycle,phase,safety,"
    "q_cmd_1,q_cmd_2,q_cmd_3,q_cmd_4,q_cmd_5,q_cmd_6,"
    "qd_cmd_1,qd_cmd_2,qd_cmd_3,qd_cmd_4,qd_cmd_5,qd_cmd_6,"
    "qdd_cmd_1,qdd_cmd_2,qdd_cmd_3,qdd_cmd_4,qdd_cmd_5,qdd_cmd_6,"
    "q_1,q_2,q_3,q_4,q_5,q_6,qd_1,qd_2,qd_3,qd_4,qd_5,qd_6,"
    "follow_err_1,follow_err_2,follow_err_3,follow_err_4,follow_err_5,follow_err_6,"
    "gripper_opening_m,gripper_holding,obj_x,obj_y,obj_z,obj_qx,obj_qy,obj_qz,obj_qw,"
    "wakeup_latency_us,compute_us,overrun";

TEST(Telemetry, HeaderIsTheContract) {
  EXPECT_EQ(telemetry_csv_header(), kContract);
}

TEST(Telemetry, RowHasOneValuePerColumnInOrder) {
  TelemetryRecord r;
  r.t_s = 1.25;
  r.cycle = 1250;
  r.phase = 5;
  r.safety = 1;
  r.q_cmd[0] = 0.5;
  r.follow_err[5] = -1e-4;
  r.gripper_opening_m = 0.14;
  r.gripper_holding = true;
  r.obj[6] = 1.0;
  r.compute_us = 7.5;
  r.overrun = true;
  char buffer[2048];
  const std::size_t n = format_telemetry_row(r, buffer, sizeof buffer);
  ASSERT_GT(n, 0u);
  const std::string row(buffer, n);
  ASSERT_EQ(row.back(), '\n');
  const auto header = telemetry_csv_header();
  EXPECT_EQ(std::count(row.begin(), row.end(), ','), std::count(header.begin(), header.end(), ','));
  EXPECT_EQ(row.rfind("1.250000,1250,5,1,0.5,", 0), 0u) << row;
  EXPECT_NE(row.find(",-0.0001,0.14"), std::string::npos) << row;  // follow_err_6, then gripper
  EXPECT_NE(row.find(",1,0,0,0,0,0,0,1,0.000,7.500,1\n"), std::string::npos) << row;
}

TEST(Telemetry, RowTooLongForTheBufferIsRefused) {
  TelemetryRecord r;
  char small[16];
  EXPECT_EQ(format_telemetry_row(r, small, sizeof small), 0u);
}

TEST(Telemetry, WriterDrainsEveryRecordToTheFile) {
  const std::string path = ::testing::TempDir() + "kr210_telemetry_writer.csv";
  SpscRing<TelemetryRecord> ring(64);
  {
    TelemetryWriter writer(path, ring);
    for (std::uint64_t i = 0; i < 5000; ++i) {
      TelemetryRecord r;
      r.cycle = i;
      while (!ring.try_push(r)) {
        std::this_thread::yield();  // the test is the producer; the writer keeps up
      }
    }
    writer.finish();
    EXPECT_EQ(writer.rows_written(), 5000u);
  }
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, kContract);
  std::uint64_t rows = 0;
  while (std::getline(in, line)) {
    ASSERT_EQ(line.rfind("0.000000," + std::to_string(rows) + ",", 0), 0u) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 5000u);
  std::remove(path.c_str());
}

TEST(Telemetry, UnwritablePathThrowsNamingIt) {
  SpscRing<TelemetryRecord> ring(16);
  try {
    TelemetryWriter writer("/nonexistent-dir/t.csv", ring);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/t.csv"), std::string::npos);
  }
}

// A full disk used to go unnoticed: the writer counted every row as written.
TEST(Telemetry, WriteErrorIsReportedAndNoRowCountsAsWritten) {
  if (!std::ifstream("/dev/full")) {
    GTEST_SKIP() << "no /dev/full";
  }
  SpscRing<TelemetryRecord> ring(64);
  TelemetryWriter writer("/dev/full", ring);
  for (std::uint64_t i = 0; i < 3000; ++i) {
    TelemetryRecord r;
    r.cycle = i;
    while (!ring.try_push(r)) {
      std::this_thread::yield();  // the writer keeps draining after the error
    }
  }
  writer.finish();
  EXPECT_TRUE(writer.failed());
  EXPECT_EQ(writer.rows_written(), 0u);
  EXPECT_NE(writer.error().find("/dev/full"), std::string::npos) << writer.error();
  EXPECT_NE(writer.error().find("No space left on device"), std::string::npos) << writer.error();
}

}  // namespace
}  // namespace kr210::control
