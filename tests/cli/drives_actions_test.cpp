// `kr210ctl drives enable|disable|reset-fault|home` without a bus: --help, homing that was neither
// configured nor asked for is bad input (exit 2, before the bus is touched), and a machine without
// the interface is exit 1 naming it, with --json on stdout each time (the bus itself:
// tests/can_backend/commissioning_vcan_test.cpp in the vcan guest).
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using kr210::cli_test::contains;
using kr210::cli_test::Output;
using kr210::cli_test::parse_json;
using kr210::cli_test::run_split;

TEST(Kr210ctlDrivesActions, AnswerHelpWithTheirOptions) {
  const Output top = run_split("drives --help");
  for (const char* sub : {"enable", "disable", "reset-fault", "home"}) {
    EXPECT_TRUE(contains(top.out, sub)) << top.out;
    const Output r = run_split(std::string("drives ") + sub + " --help");
    EXPECT_EQ(r.status, 0) << sub;
    EXPECT_TRUE(contains(r.out, "--json")) << sub;
    EXPECT_TRUE(contains(r.out, "--can-config")) << sub;
  }
  EXPECT_TRUE(contains(run_split("drives home --help").out, "--method"));
  EXPECT_TRUE(contains(run_split("drives home --help").out, "--joint"));
  EXPECT_TRUE(contains(run_split("drives enable --help").out, "--hold"));
}

TEST(Kr210ctlDrivesActions, HomingNobodyConfiguredIsExit2BeforeTheBus) {
  // config/can.yaml has homing: none everywhere; the interface does not exist, and is never
  // opened: the refusal comes first.
  for (const std::string args :
       {"drives home --json --interface kr210nosuch0",
        "drives home --json --joint 3 --interface kr210nosuch0",
        "drives home --json --joint 3 --method 17 --interface kr210nosuch0",
        "drives home --json --joint 7", "drives enable --json --hold -1"}) {
    const Output r = run_split(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    const auto j = parse_json(r);
    EXPECT_EQ(j["exit_status"], 2) << args;
    EXPECT_FALSE(contains(j["error"].get<std::string>(), "kr210nosuch0")) << j.dump();
  }
  EXPECT_TRUE(
      contains(parse_json(run_split("drives home --json --joint 3"))["error"].get<std::string>(),
               "homing: none"));
}

TEST(Kr210ctlDrivesActions, NoBusIsExit1WithJsonNamingTheInterface) {
  for (const char* sub : {"enable", "disable", "reset-fault", "home --joint 2 --method 37"}) {
    const Output r = run_split(std::string("drives ") + sub + " --json --interface kr210nosuch0");
    EXPECT_EQ(r.status, 1) << sub << "\n" << r.err;
    const auto j = parse_json(r);
    EXPECT_EQ(j["exit_status"], 1) << sub;
    EXPECT_EQ(j["ok"], false) << sub;
    EXPECT_TRUE(contains(j["error"].get<std::string>(), "kr210nosuch0")) << j.dump();
  }
}

}  // namespace
