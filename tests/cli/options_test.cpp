// The command line's one set of rules (issue 14 "Inputs that crash, hang or run away", issue 15
// "One command line"): every number through one validator (exit 2 naming option, value and
// range), speed in percent 1..100, joints in radians with --deg, the exit-code rule, the flag
// names and their old aliases, --version.
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <sstream>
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

/// The subcommand paths of `kr210ctl PREFIX --help` ("fk", "drives enable", "plan ptp", ...).
std::vector<std::string> subcommands_of(const std::string& prefix) {
  std::vector<std::string> out;
  const std::string help = run_split(prefix + " --help").out;
  std::istringstream lines(help);
  std::string line;
  bool in_list = false;
  while (std::getline(lines, line)) {
    if (line == "Subcommands:") {
      in_list = true;
      continue;
    }
    std::smatch m;
    if (in_list && std::regex_search(line, m, std::regex(R"(^  ([a-z][a-z-]*)  )"))) {
      const std::string path = (prefix.empty() ? "" : prefix + " ") + m[1].str();
      const std::vector<std::string> nested = subcommands_of(path);
      out.push_back(path);
      out.insert(out.end(), nested.begin(), nested.end());
    } else if (line.empty()) {
      in_list = false;
    }
  }
  return out;
}

// Every number option and positional of every command, found in their --help (FLOAT, INT, UINT),
// refuses NaN, infinity and hex with the same message (issue 31, item 12: view --rate nan, serve
// --rate 0x100, serve --object-xyz nan and drives enable --hold nan were accepted, as every option
// checked with CLI11's own Range was). A number option added later without the one validator of
// numbers.hpp fails here.
TEST(Kr210ctlNumbers, EveryNumberOptionOfEveryCommandRefusesNanInfAndHexAlike) {
  const std::vector<std::string> commands = subcommands_of("");
  ASSERT_GE(commands.size(), 15u);
  int checked = 0;
  const std::regex number_line(
      R"(^  (?:-[a-z],)?(--[a-z][a-z-]*|[a-z][a-z_]*) (FLOAT|INT|UINT)\b)");
  for (const std::string& command : commands) {
    const std::string help = run_split(command + " --help").out;
    // Good values for a command's number positionals (fk's joints, ik's pose), given when an
    // option is checked: without them CLI11 hands the option's values to the positional.
    std::string positionals;
    if (std::smatch p;
        std::regex_search(help, p, std::regex(R"(\n  [a-z][a-z_]* FLOAT x (\d+))"))) {
      for (int i = 0; i < std::stoi(p[1].str()); ++i) {
        positionals += " 0";
      }
    }
    std::istringstream lines(help);
    std::string line;
    while (std::getline(lines, line)) {
      std::smatch m;
      if (!std::regex_search(line, m, number_line)) {
        continue;
      }
      const std::string name = m[1].str();
      const bool option = name.rfind("--", 0) == 0;
      std::smatch count_match;
      const int count = std::regex_search(line, count_match, std::regex(R"( x (\d+))"))
                            ? std::stoi(count_match[1].str())
                            : 1;
      for (const std::string value : {"nan", "inf", "0x10"}) {
        std::string args = command + (option ? positionals + " " + name : std::string());
        for (int i = 0; i < count; ++i) {
          args += " " + value;
        }
        // A value let through starts the command (serve would run until stopped): bounded.
        const Output r = run_split(args, "timeout 20 ");
        EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, name + ": '" + value + "': not a")) << args << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, " number in [")) << args << "\n" << r.err;
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 40);  // the --help parsing found the options
}

// "-inf" read as a short option: "At least 6 required but received 5" before; "-.5" as one too.
TEST(Kr210ctlNumbers, MinusInfAndNanAreRefusedAsNumbersAndMinusPointFiveIsRead) {
  for (const std::string word : {"-inf", "-nan", "-Infinity"}) {
    const Output r = run_split("fk " + word + " 0 0 0 0 0 --json");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(contains(r.err, "'" + word + "': not a number")) << r.err;
    EXPECT_FALSE(contains(r.err, "required but received")) << r.err;
    EXPECT_EQ(kr210::cli_test::parse_json(r)["exit_status"], 2);
  }
  const Output half = run_split("fk -.5 0 0 0 0 0 --json");
  ASSERT_EQ(half.status, 0) << half.err;
  EXPECT_EQ(half.out, run_split("fk -0.5 0 0 0 0 0 --json").out);
}

// A result that cannot be written is a failure (issue 31, item 12: plot reported success).
TEST(Kr210ctlExitCodes, AResultThatCannotReachStdoutIsExitOne) {
  if (!std::filesystem::exists("/dev/full")) {
    GTEST_SKIP() << "no /dev/full";
  }
  const Output fk = run_split("fk 0 0 0 0 0 0 --json >/dev/full");
  EXPECT_EQ(fk.status, 1) << fk.err;
  EXPECT_TRUE(contains(fk.err, "cannot write the result to stdout")) << fk.err;
  EXPECT_EQ(run_split("plan ptp 0.1 0 0 0 0 0 >/dev/full").status, 1);
}

// jitter --duration 1 at 1 kHz reported 1392-1414 cycles: the controlled stop after the
// duration was counted too (issue 31, item 11). Bounds generous: a loaded machine skips periods.
TEST(Kr210ctlSmallOnes, JitterCountsTheCyclesOfTheDurationAskedFor) {
  const Output r = run_split("jitter --duration 1 --rate 1000 --priority 0 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = kr210::cli_test::parse_json(r);
  EXPECT_LE(j["cycles"].get<long>(), 1150) << r.out;
  EXPECT_GE(j["cycles"].get<long>() + j["skipped_periods"].get<long>(), 800) << r.out;
}

// telemetry printed the 72 phases of a nine-run file on one line (issue 31, item 11).
TEST(Kr210ctlSmallOnes, TelemetrySummaryLinesAreWrapped) {
  const auto dir = kr210::cli_test::scratch_dir("telemetry-wrap");
  const std::string csv = (dir / "t.csv").string();
  ASSERT_EQ(run_split("pick-place --all --speed 100 --telemetry '" + csv + "' --json").status, 0);
  const Output r = run_split("telemetry '" + csv + "'");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  std::istringstream lines(r.out);
  std::string line;
  int phase_lines = 0;
  bool in_phases = false;
  while (std::getline(lines, line)) {
    if (contains(line, csv)) {
      continue;  // the path, as long as it is
    }
    EXPECT_LE(line.size(), 100u) << line;
    in_phases = contains(line, "  phases:") || (in_phases && line.rfind("    ", 0) == 0);
    phase_lines += in_phases ? 1 : 0;
  }
  EXPECT_GE(phase_lines, 5) << r.out;
  std::filesystem::remove_all(dir);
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
  const Output r = run_split("run --backend loopback --joints 300 0 0 0 0 0");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "joint 1 = 300 rad is outside its limits [-3.2289, 3.2289] rad"))
      << r.err;
  EXPECT_FALSE(contains(r.err, "loopback: configured")) << r.err;
  EXPECT_FALSE(contains(r.err, "add --deg")) << r.err;  // 300 deg does not fit either
  const Output ptp = run_split("plan ptp 300 0 0 0 0 0");
  EXPECT_EQ(ptp.status, 2) << ptp.err;
  EXPECT_TRUE(contains(ptp.err, "[-3.2289, 3.2289]")) << ptp.err;
}

// run --target, the old spelling, keeps its old unit (issue 31, item 3): it was degrees, and it
// silently became radians (--target 1 0 0 0 0 0 turned J1 by 57 deg instead of 1 deg).
TEST(Kr210ctlUnits, OldTargetSpellingKeepsDegreesAndSaysSo) {
  const auto cycles = [](const std::string& joints) {
    const Output r = run_split("run --clock stepped --backend loopback --json " + joints);
    EXPECT_EQ(r.status, 0) << joints << "\n" << r.err;
    const auto j = kr210::cli_test::parse_json(r);
    return j.is_object() ? j["cycles"].get<long>() : -1L;
  };
  const Output old_spelling =
      run_split("run --clock stepped --backend loopback --json --target 1 0 0 0 0 0");
  EXPECT_TRUE(contains(old_spelling.err, "--target is the old spelling")) << old_spelling.err;
  EXPECT_TRUE(contains(old_spelling.err, "degrees")) << old_spelling.err;
  const long one_degree = cycles("--joints 0.017453292519943295 0 0 0 0 0");
  EXPECT_EQ(cycles("--target 1 0 0 0 0 0"), one_degree);
  EXPECT_NE(cycles("--joints 1 0 0 0 0 0"), one_degree);
  EXPECT_EQ(cycles("--target 1 0 0 0 0 0 --deg"), one_degree);
  // --rad, the old way to give radians, still does.
  EXPECT_EQ(cycles("--target 1 0 0 0 0 0 --rad"), cycles("--joints 1 0 0 0 0 0"));
  const Output far = run_split("run --backend loopback --target 300 0 0 0 0 0");
  EXPECT_EQ(far.status, 2) << far.err;
  EXPECT_TRUE(contains(far.err, "--target: joint 1 = 300 deg is outside its limits")) << far.err;
  EXPECT_EQ(run_split("run --backend loopback --target 1 0 0 0 0 0 --joints 0 0 0 0 0 0").status,
            2);
}

// The degrees hint (issue 31, item 6): -1.57 rad on J2 is a radian value beyond the limit, not
// degrees; 90 rad of pitch is degrees.
TEST(Kr210ctlUnits, DegreesHintOnlyBeyondAFullTurn) {
  const Output fk = run_split("fk 0 -1.57 0 0 0 0 --json");
  EXPECT_EQ(fk.status, 0);
  EXPECT_TRUE(contains(fk.err, "joint 2 = -1.57 rad is outside its limits")) << fk.err;
  EXPECT_TRUE(contains(fk.err, "below its lower limit")) << fk.err;
  EXPECT_FALSE(contains(fk.err, "degrees")) << fk.err;
  const Output ik = run_split("ik 2.153 0 1.946 0 90 0 --json");
  EXPECT_TRUE(contains(ik.err, "pitch = 90 rad")) << ik.err;
  EXPECT_TRUE(contains(ik.err, "add --deg")) << ik.err;
  EXPECT_FALSE(contains(run_split("ik 2.153 0 1.946 0 90 0 --deg --json").err, "add --deg"));
  EXPECT_FALSE(contains(run_split("ik 2.153 0 1.946 0 1.5 0 --json").err, "add --deg"));
  EXPECT_TRUE(contains(run_split("plan ptp 0 -1.57 0 0 0 0").err, "below its lower limit"));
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
