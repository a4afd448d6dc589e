// The command line's one set of rules (issue 14 "Inputs that crash, hang or run away", issue 15
// "One command line"): every number through one validator (exit 2 naming option, value and
// range), speed in percent 1..100, joints in radians with --deg, the exit-code rule, the flag
// names and their old aliases, --version.
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace {

using kr210::cli_test::contains;
using kr210::cli_test::Output;
using kr210::cli_test::run_split;

// Malformed numbers: before, "" read as 0, "010" as 8, "0x10" as 16, and NaN passed every
// range check (jitter busy-looped at --rate nan; --duration nan, --gripper-force nan,
// --remove-object-at nan and busload --rate nan were ignored).
TEST(Kr210ctlNumbers, MalformedAndNonFiniteNumbersExitTwoNamingTheOptionAndRange) {
  struct Case {
    std::string arguments;
    std::string option;  // the name the message must carry
    std::string range;   // the allowed range it must state
  };
  const std::vector<Case> cases = {
      {"fk '' 0 0 0 0 0", "joints", "[-1000000, 1000000]"},
      {"fk 010 0 0 0 0 0", "joints", "octal"},
      {"fk 0x10 0 0 0 0 0", "joints", "[-1000000, 1000000]"},
      {"fk 1.5abc 0 0 0 0 0", "joints", "[-1000000, 1000000]"},
      {"fk 1e999 0 0 0 0 0", "joints", "[-1000000, 1000000]"},
      {"ik 1 0 nan 0 0 0", "pose", "[-1000000, 1000000]"},
      {"jitter --rate nan", "--rate", "[100, 4000] Hz"},
      {"jitter --rate inf", "--rate", "[100, 4000] Hz"},
      {"jitter --rate 5000", "--rate", "[100, 4000] Hz"},
      {"jitter --duration nan", "--duration", "[0.001, 86400] s"},
      {"jitter --priority 010", "--priority", "[0, 99]"},
      {"pick-place --gripper-force nan", "--gripper-force", "[0, 10000] N"},
      {"pick-place --gripper-force -5", "--gripper-force", "[0, 10000] N"},
      {"pick-place --remove-object-at nan", "--remove-object-at", "[0, 86400] s"},
      {"pick-place --target 010", "--spawn", "whole number"},
      {"busload --rate nan", "--rate", "[1, 100000] Hz"},
      {"busload --bitrate 1e6", "--bitrate", "[10000, 1000000] bit/s"},
      {"plan ptp nan 0 0 0 0 0", "joints", "[-1000000, 1000000]"},
      {"plan ptp inf 0 0 0 0 0", "joints", "[-1000000, 1000000]"},
      {"plan lin 2 0 1 0 0 nan", "pose", "[-1000000, 1000000]"},
      {"plan ptp 0 0 0 0 0 0 --from 0 0 0 0 0 nan", "--from", "[-1000000, 1000000]"},
      {"plan ptp 0.1 0 0 0 0 0 --period 0", "--period", "[0.0001, 1] s"},
      {"run --repeat -1", "--repeat", "[0, 1000000]"},
      {"can-check --listen nan", "--listen", "[0, 3600] s"},
  };
  for (const Case& c : cases) {
    const Output r = run_split(c.arguments);
    EXPECT_EQ(r.status, 2) << c.arguments << "\n" << r.out << r.err;
    EXPECT_TRUE(contains(r.err, c.option + ":")) << c.arguments << "\n" << r.err;
    EXPECT_TRUE(contains(r.err, c.range)) << c.arguments << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << c.arguments << "\n" << r.out;  // nothing half-done on stdout
  }
  // The value itself is named.
  EXPECT_TRUE(contains(run_split("jitter --rate 5000").err, "5000"));
  EXPECT_TRUE(contains(run_split("fk 010 0 0 0 0 0").err, "'010'"));
}

TEST(Kr210ctlNumbers, PlainDecimalsInEveryFormAreAccepted) {
  for (const std::string value : {"0", "-0", "+0.5", ".5", "5.", "1e-3", "2.5E+0", "-1.25"}) {
    const Output r = run_split("fk " + value + " 0 0 0 0 0 --json");
    EXPECT_EQ(r.status, 0) << value << "\n" << r.err;
  }
}

// Speed overrides: before, plan lin/pick-place --speed 0.001 ended in std::bad_alloc and plan ptp
// --speed 1e-6 printed CSV without end; run --speed was a fraction.
TEST(Kr210ctlSpeed, SpeedIsPercentOneToHundredEverywhere) {
  for (const std::string command :
       {"plan ptp 0.1 0 0 0 0 0", "plan lin 2.0 0.2 1.9 0 0 0", "pick-place --spawn 1",
        "run --clock stepped --backend loopback"}) {
    for (const std::string speed : {"0.001", "1e-6", "0", "-5", "101", "nan"}) {
      // The old code ran out of memory or printed without end here: bound it in time too.
      const Output r = run_split(command + " --speed " + speed, "timeout 60 ");
      EXPECT_EQ(r.status, 2) << command << " --speed " << speed << "\n" << r.err;
      EXPECT_TRUE(contains(r.err, "--speed:")) << r.err;
      EXPECT_TRUE(contains(r.err, "[1, 100] %")) << r.err;
      EXPECT_LT(r.out.size(), 1000u) << command;  // no CSV, no run
    }
    // A fraction gets the percent it most likely meant.
    const Output half = run_split(command + " --speed 0.5");
    EXPECT_EQ(half.status, 2) << command;
    EXPECT_TRUE(contains(half.err, "looks like a fraction")) << half.err;
    EXPECT_TRUE(contains(half.err, "--speed 50")) << half.err;
  }
  // run's --speed is percent: 100 is full speed, and 50 % takes longer than 100 %.
  const Output full = run_split("run --clock stepped --backend loopback --speed 100 --json");
  const Output half = run_split("run --clock stepped --backend loopback --speed 50 --json");
  ASSERT_EQ(full.status, 0) << full.err;
  ASSERT_EQ(half.status, 0) << half.err;
  auto full_json = kr210::cli_test::parse_json(full);
  auto half_json = kr210::cli_test::parse_json(half);
  EXPECT_EQ(full_json["speed_percent"], 100.0);
  EXPECT_GT(half_json["cycles"].get<long>(), full_json["cycles"].get<long>());
  // --speed 1 in run (where it used to mean 100 %) is 1 %, with a warning that says so.
  const Output one = run_split(
      "run --clock stepped --backend loopback --speed 1 --joints 0.01 0 0 "
      "0 0 0 --json");
  EXPECT_EQ(one.status, 0) << one.err;
  EXPECT_TRUE(contains(one.err, "write --speed 100")) << one.err;
}

// Joints are radians everywhere, --deg switches; a value that only fits in degrees is named.
TEST(Kr210ctlUnits, JointsInRadiansWithDegAndTheLikelyMistakeNamed) {
  // run used to take degrees: its old default target in degrees is now an error that names
  // --deg, before any backend is brought up.
  const Output degrees = run_split(
      "run --clock stepped --backend loopback --joints 30 10 -20 45 "
      "30 60");
  EXPECT_EQ(degrees.status, 2) << degrees.err;
  EXPECT_TRUE(contains(degrees.err, "joint 1 = 30 rad")) << degrees.err;
  EXPECT_TRUE(contains(degrees.err, "add --deg")) << degrees.err;
  EXPECT_FALSE(contains(degrees.err, "loopback: active")) << degrees.err;
  // The same values with --deg run.
  const Output with_deg = run_split(
      "run --clock stepped --backend loopback --deg --joints 30 10 "
      "-20 45 30 60 --json");
  ASSERT_EQ(with_deg.status, 0) << with_deg.err;
  // --rad is a no-op alias now, --target the old name of --joints.
  EXPECT_EQ(run_split("run --clock stepped --backend loopback --rad --target 0.5 0.1 -0.3 0.7 "
                      "0.5 1 --json")
                .status,
            0);
  // plan ptp: the same check and the same exit status (it used to exit 1).
  const Output plan = run_split("plan ptp 30 0 0 0 0 0");
  EXPECT_EQ(plan.status, 2) << plan.err;
  EXPECT_TRUE(contains(plan.err, "add --deg")) << plan.err;
  EXPECT_EQ(run_split("plan ptp 30 0 0 0 0 0 --deg --period 0.1").status, 0);
  // fk computes beyond the limits, with a warning naming --deg.
  const Output fk = run_split("fk 90 0 0 0 0 0 --json");
  EXPECT_EQ(fk.status, 0);
  EXPECT_TRUE(contains(fk.err, "add --deg")) << fk.err;
  // An ik position in millimetres.
  const Output ik = run_split("ik 2153 0 1946 0 0 0");
  EXPECT_EQ(ik.status, 2) << ik.out << ik.err;
  EXPECT_TRUE(contains(ik.err, "millimetres")) << ik.err;
  EXPECT_TRUE(contains(ik.err, "2.153 0 1.946")) << ik.err;
  // Far but not implausible stays "unreachable", exit 1.
  EXPECT_EQ(run_split("ik 10 0 1 0 0 0").status, 1);
  EXPECT_EQ(run_split("pick-place --target-xyz 2600 900 911").status, 2);
}

// run --target 300 ...: exit 2 naming the joint and its limits, before activation (it used to be
// rejected after the backend came up, as "invalid_input").
TEST(Kr210ctlExitCodes, RunTargetBeyondItsLimitExitsTwoBeforeTheBackend) {
  const Output r = run_split("run --backend loopback --target 300 0 0 0 0 0");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "joint 1 = 300 rad is outside its limits [-3.2289, 3.2289] rad"))
      << r.err;
  EXPECT_FALSE(contains(r.err, "loopback: configured")) << r.err;
  EXPECT_FALSE(contains(r.err, "add --deg")) << r.err;  // 300 deg does not fit either
  const Output ptp = run_split("plan ptp 300 0 0 0 0 0");
  EXPECT_EQ(ptp.status, 2) << ptp.err;
  EXPECT_TRUE(contains(ptp.err, "[-3.2289, 3.2289]")) << ptp.err;
}

// Missing SocketCAN is the machine failing the command, the same code everywhere: 1.
TEST(Kr210ctlExitCodes, MissingSocketCanIsExitOneEverywhere) {
  const Output check = run_split("can-check");
  if (check.status == 0) {
    GTEST_SKIP() << "SocketCAN works here; the vcan tests cover the bus";
  }
  ASSERT_EQ(check.status, 1) << check.out;
  const std::string can = std::string(KR210_SOURCE_DIR) + "/config/can.yaml";
  const Output run = run_split("run --backend can --repeat 1 --can-config " + can);
  const Output pick =
      run_split("pick-place --backend can --clock realtime --spawn 1 --can-config " + can);
  const Output pick_json =
      run_split("pick-place --backend can --clock realtime --spawn 1 --json --can-config " + can);
  EXPECT_EQ(run.status, 1) << run.err;
  EXPECT_EQ(pick.status, 1) << pick.err;
  EXPECT_EQ(pick_json.status, 1) << pick_json.err;
  auto json = kr210::cli_test::parse_json(pick_json);
  EXPECT_EQ(json["exit_status"], 1);
  EXPECT_TRUE(json["error"].is_string());
}

TEST(Kr210ctlExitCodes, SpawnZeroAndMinusOneAreTheSameErrorAndForceMustBePositive) {
  const Output zero = run_split("pick-place --target 0");
  const Output minus = run_split("pick-place --target -1");
  const Output ten = run_split("pick-place --spawn 10");
  for (const Output* r : {&zero, &minus, &ten}) {
    EXPECT_EQ(r->status, 2) << r->err;
    EXPECT_TRUE(contains(r->err, "choose 1..9")) << r->err;
  }
  EXPECT_EQ(run_split("pick-place --gripper-force -5").status, 2);
  EXPECT_EQ(run_split("pick-place --backend loopback --gripper-force 5").status, 2);
  EXPECT_EQ(run_split("pick-place --backend can --clock stepped").status, 2);
}

TEST(Kr210ctlFlags, NewNamesAndTheirOldAliases) {
  const std::string can = std::string(KR210_SOURCE_DIR) + "/config/can.yaml";
  const Output new_name = run_split("busload --json --can-config " + can);
  const Output old_name = run_split("busload --json --config " + can);
  ASSERT_EQ(new_name.status, 0) << new_name.err;
  ASSERT_EQ(old_name.status, 0) << old_name.err;
  EXPECT_EQ(new_name.out, old_name.out);
  EXPECT_TRUE(new_name.err.empty()) << new_name.err;
  EXPECT_TRUE(contains(old_name.err, "deprecated")) << old_name.err;
  EXPECT_TRUE(contains(old_name.err, "--can-config")) << old_name.err;
  EXPECT_EQ(run_split("busload --config " + can + " --can-config " + can).status, 2);

  // run: --clock stepped and the old --stepped give the same run.
  const Output clock = run_split("run --backend loopback --clock stepped --json");
  const Output stepped = run_split("run --backend loopback --stepped --json");
  ASSERT_EQ(clock.status, 0) << clock.err;
  ASSERT_EQ(stepped.status, 0) << stepped.err;
  EXPECT_EQ(kr210::cli_test::parse_json(clock)["cycles"],
            kr210::cli_test::parse_json(stepped)["cycles"]);
  EXPECT_EQ(kr210::cli_test::parse_json(clock)["clock"], "stepped");
  EXPECT_EQ(run_split("run --backend loopback --stepped --clock realtime").status, 2);

  // pick-place: --spawn N and the old --target N pick the same location.
  const Output spawn = run_split("pick-place --backend loopback --spawn 3 --json");
  const Output target = run_split("pick-place --backend loopback --target 3 --json");
  ASSERT_EQ(spawn.status, 0) << spawn.err;
  ASSERT_EQ(target.status, 0) << target.err;
  EXPECT_EQ(kr210::cli_test::parse_json(spawn)["runs"][0]["target"],
            kr210::cli_test::parse_json(target)["runs"][0]["target"]);
  EXPECT_EQ(kr210::cli_test::parse_json(spawn)["runs"][0]["spawn"], 3);

  const Output version = run_split("--version");
  EXPECT_EQ(version.status, 0);
  EXPECT_EQ(version.out, std::string("kr210ctl ") + KR210_VERSION + "\n");
}

TEST(Kr210ctlFlags, EveryCommandAnswersHelpWithTheNewNames) {
  struct Case {
    std::string command;
    std::vector<std::string> options;
  };
  const std::vector<Case> cases = {
      {"run",
       {"--joints", "--target", "--deg", "--rad", "--clock", "--stepped", "--speed", "--telemetry",
        "--histogram", "--json", "--can-config"}},
      {"pick-place",
       {"--spawn", "--target", "--target-xyz", "--all", "--speed", "--clock", "--gripper-force",
        "--remove-object-at", "--json"}},
      {"busload", {"--can-config", "--config", "--rate", "--json"}},
      {"plan ptp", {"--from", "--deg", "--speed", "--period"}},
      {"jitter", {"--rate", "--duration", "--priority", "--json"}},
      {"fk", {"--deg", "--json"}},
      {"ik", {"--seed", "--deg", "--json"}},
  };
  for (const Case& c : cases) {
    const Output r = run_split(c.command + " --help");
    EXPECT_EQ(r.status, 0) << c.command;
    for (const std::string& option : c.options) {
      EXPECT_TRUE(contains(r.out, option)) << c.command << " --help lacks " << option;
    }
  }
  EXPECT_TRUE(contains(run_split("run --help").out, "1 to 100"));
}

}  // namespace
