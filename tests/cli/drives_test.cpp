// `kr210ctl drives`: its subcommands answer --help with the shared options, bad input is exit 2
// and a machine without the bus is exit 1, with --json on stdout in every case (the bus itself:
// tests/can_backend/drives_vcan_test.cpp in the vcan guest).
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using kr210::cli_test::Output;
using kr210::cli_test::parse_json;
using kr210::cli_test::run_split;

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(Kr210ctlDrives, ScanAndStatusAnswerHelpWithTheSharedOptions) {
  const Output top = run_split("drives --help");
  EXPECT_EQ(top.status, 0);
  EXPECT_TRUE(has(top.out, "scan")) << top.out;
  EXPECT_TRUE(has(top.out, "status")) << top.out;
  for (const char* sub : {"scan", "status"}) {
    const Output r = run_split(std::string("drives ") + sub + " --help");
    EXPECT_EQ(r.status, 0) << sub;
    for (const char* option :
         {"--can-config", "--interface", "--json", "--timeout-ms", "--listen-ms"}) {
      EXPECT_TRUE(has(r.out, option)) << sub << " --help lacks " << option;
    }
  }
}

TEST(Kr210ctlDrives, BadInputIsExit2WithJson) {
  for (const std::string args : {"drives scan --json --can-config /nonexistent/can.yaml",
                                 "drives status --json --timeout-ms 0",
                                 "drives scan --json --listen-ms -5", "drives --json"}) {
    const Output r = run_split(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    const auto j = parse_json(r);
    EXPECT_EQ(j["exit_status"], 2) << args;
    EXPECT_TRUE(j["error"].is_string()) << args;
  }
}

TEST(Kr210ctlDrives, NoBusIsExit1WithJsonNamingTheInterface) {
  const Output check = run_split("can-check --interface kr210nosuch0");
  ASSERT_EQ(check.status, 1) << check.out;
  for (const char* sub : {"scan", "status"}) {
    const Output r = run_split(std::string("drives ") + sub + " --json --interface kr210nosuch0");
    EXPECT_EQ(r.status, 1) << sub << "\n" << r.err;
    const auto j = parse_json(r);
    EXPECT_EQ(j["exit_status"], 1);
    EXPECT_TRUE(has(j["error"].get<std::string>(), "kr210nosuch0")) << j.dump();
  }
}

}  // namespace
