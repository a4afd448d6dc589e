// The text form of `kr210ctl drives enable|disable|reset-fault|home` (issue 31, item 1): before,
// the printer read position_counts and sto_active from every node, which disable and reset-fault
// do not have, and `drives disable` ended in "[json.exception.type_error.302] type must be
// boolean, but is number" with no per-node line. The fixtures are the JSON objects the actions
// build (cmd_drives_actions.cpp); the vcan tests run the real commands in text mode.
#include "drives_text.hpp"

#include "cli_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

namespace {

using kr210::cli::drives_action_text;
using kr210::cli_test::contains;

using nlohmann::json;

int drives_text_lines(const std::string& text) {
  int n = 0;
  for (const char c : text) {
    n += c == '\n' ? 1 : 0;
  }
  return n;
}

TEST(DrivesText, DisableNamesEveryNodeAndItsState) {
  json nodes = json::array();
  for (int j = 1; j <= 6; ++j) {
    nodes.push_back(
        {{"joint", j}, {"node", j}, {"state", "switch on disabled"}, {"statusword", "0x0250"}});
  }
  nodes[3] = {{"joint", 4}, {"node", 4}, {"state", "no answer"}};
  const json result{{"action", "disable"},
                    {"nodes", nodes},
                    {"ok", false},
                    {"error", "node 4: no SDO answer"},
                    {"exit_status", 1}};
  std::string text;
  ASSERT_NO_THROW(text = drives_action_text(result));
  EXPECT_EQ(drives_text_lines(text), 6) << text;
  EXPECT_TRUE(contains(text, "node 1 (A1): switch on disabled, statusword 0x0250\n")) << text;
  EXPECT_TRUE(contains(text, "node 4 (A4): no answer\n")) << text;
  EXPECT_FALSE(contains(text, "SDO answer")) << "the error goes to stderr once, not here too:\n"
                                             << text;
}

TEST(DrivesText, ResetFaultShowsBeforeAfterAndTheErrorCode) {
  const json result{{"action", "reset-fault"},
                    {"nodes",
                     {{{"joint", 2},
                       {"node", 2},
                       {"state_before", "fault"},
                       {"was_in_fault", true},
                       {"error_code", "0x8611"},
                       {"state", "switch on disabled"},
                       {"statusword", "0x0250"}},
                      {{"joint", 3},
                       {"node", 3},
                       {"state_before", "switch on disabled"},
                       {"was_in_fault", false},
                       {"state", "switch on disabled"},
                       {"statusword", "0x0250"}}}},
                    {"ok", true}};
  std::string text;
  ASSERT_NO_THROW(text = drives_action_text(result));
  EXPECT_EQ(drives_text_lines(text), 2) << text;
  EXPECT_TRUE(contains(text,
                       "node 2 (A2): fault -> switch on disabled, statusword 0x0250, error code "
                       "0x8611\n"))
      << text;
  EXPECT_TRUE(contains(text, "node 3 (A3): switch on disabled -> switch on disabled")) << text;
}

TEST(DrivesText, EnableSaysWhatHappenedAndTheStateAtTheEnd) {
  json nodes = json::array();
  json at_end = json::array();
  for (int j = 1; j <= 6; ++j) {
    nodes.push_back({{"joint", j},
                     {"node", j},
                     {"state", "operation enabled"},
                     {"statusword", "0x0237"},
                     {"position_counts", 1000 * j},
                     {"sto_active", false}});
    at_end.push_back("switch on disabled");
  }
  const json result{{"action", "enable"}, {"nodes", nodes},   {"enabled", true},
                    {"held_s", 2.5},      {"disabled", true}, {"states_at_end", at_end},
                    {"ok", true}};
  const std::string text = drives_action_text(result);
  EXPECT_EQ(drives_text_lines(text), 7) << text;
  EXPECT_TRUE(contains(text,
                       "node 6 (A6): before disabling: operation enabled, statusword 0x0237, "
                       "position 6000 counts\n"))
      << text;
  EXPECT_TRUE(contains(text,
                       "every drive was enabled, held the position 2.5 s; then disabled, state "
                       "at the end: switch on disabled, switch on disabled,"))
      << text;
}

TEST(DrivesText, RefusedEnableWithStoIsNotCalledEnabled) {
  json nodes = json::array();
  for (int j = 1; j <= 6; ++j) {
    nodes.push_back({{"joint", j},
                     {"node", j},
                     {"state", "switched on"},
                     {"statusword", "0x0233"},
                     {"position_counts", 0},
                     {"sto_active", j == 4}});
  }
  const json result{{"action", "enable"}, {"nodes", nodes}, {"enabled", false},
                    {"disabled", true},   {"ok", false},    {"error", "STO active on node 4"}};
  const std::string text = drives_action_text(result);
  EXPECT_TRUE(contains(text,
                       "node 4 (A4): before disabling: switched on, statusword 0x0233, position "
                       "0 counts, STO active\n"))
      << text;
  EXPECT_TRUE(contains(text, "not enabled; then disabled")) << text;
  EXPECT_FALSE(contains(text, "every drive was enabled")) << text;
}

TEST(DrivesText, HomeSaysWhichJointWasHomedAndHow) {
  const json result{{"action", "home"},
                    {"homed",
                     {{{"joint", 1},
                       {"node", 1},
                       {"method", 37},
                       {"position_before_counts", 500},
                       {"position_after_counts", 0}}}},
                    {"nodes", json::array()},
                    {"disabled", true},
                    {"ok", true}};
  EXPECT_TRUE(contains(drives_action_text(result),
                       "joint 1 homed by method 37: position 500 -> 0 counts; then disabled"))
      << drives_action_text(result);
}

TEST(DrivesText, AnyShapeOfResultIsPrintedWithoutThrowing) {
  // Keys of the wrong type or missing: still lines, never an exception.
  for (const json& result :
       {json(nullptr), json::object(), json{{"nodes", 3}}, json{{"nodes", {1, "x", nullptr}}},
        json{{"nodes", {{{"node", "one"}, {"sto_active", 1}, {"position_counts", "x"}}}}},
        json{{"action", "home"}, {"homed", {{{"joint", "a"}}}}, {"disabled", 1}},
        json{{"action", "enable"}, {"disabled", true}, {"states_at_end", {1, 2}}}}) {
    EXPECT_NO_THROW((void)drives_action_text(result)) << result.dump();
  }
}

}  // namespace
