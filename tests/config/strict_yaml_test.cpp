// The strict YAML reader under every loader: what plain YAML::Load let through (duplicate keys,
// keys that are sequences or mappings, a second document, quoted numbers, leading zeros, deep
// nesting, huge files) is refused with "file:line:col: key 'a.b': found X; expected Y".
#include "alloc_guard.hpp"
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include "config_text.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <string>

#include <unistd.h>

namespace kr210::config {
namespace {

using kr210::config::test::line_of;
using kr210::config::test::read_text;
using kr210::config::test::replaced;

using Loader = std::function<void(const std::string& text)>;

struct Shipped {
  std::string name;
  std::string text;
  Loader load;
};

// Every loader with its shipped file; the error file name is "t.yaml".
std::vector<Shipped> shipped() {
  return {
      {"robot", read_text(default_robot_path()),
       [](const std::string& t) { (void)load_robot_from_string(t, "t.yaml"); }},
      {"scene", read_text(default_scene_path()),
       [](const std::string& t) { (void)load_scene_from_string(t, "t.yaml"); }},
      {"controller", read_text(default_controller_path()),
       [](const std::string& t) { (void)load_controller_from_string(t, "t.yaml"); }},
      {"can", read_text(default_can_config_path()),
       [](const std::string& t) { (void)parse_can_config(t, "t.yaml"); }},
  };
}

// The ConfigError `load` throws on `text` (any other exception or none is a failure).
std::optional<ConfigError> error_of(const Loader& load, const std::string& text) {
  try {
    load(text);
  } catch (const ConfigError& e) {
    const std::string prefix =
        e.file() + ":" + std::to_string(e.line()) + ":" + std::to_string(e.column()) + ": key '";
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u) << e.what();
    EXPECT_GT(e.line(), 0) << e.what();
    EXPECT_GT(e.column(), 0) << e.what();
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a ConfigError: " << e.what();
    return std::nullopt;
  }
  ADD_FAILURE() << "accepted";
  return std::nullopt;
}

Loader controller() {
  return [](const std::string& t) { (void)load_controller_from_string(t, "t.yaml"); };
}
Loader can() {
  return [](const std::string& t) { (void)parse_can_config(t, "t.yaml"); };
}
Loader robot() {
  return [](const std::string& t) { (void)load_robot_from_string(t, "t.yaml"); };
}

TEST(StrictYaml, ShippedFilesStillLoad) {
  for (const Shipped& s : shipped()) {
    EXPECT_NO_THROW(s.load(s.text)) << s.name;
  }
}

TEST(StrictYaml, DuplicateKeyIsRefusedAtItsSecondOccurrence) {
  // The case: the second bitrate (0) was never validated, the first won.
  const std::string can_text =
      replaced(read_text(default_can_config_path()), "fd: false", "bitrate: 0\nfd: false");
  const auto e = error_of(can(), can_text);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key_path(), "bitrate");
  EXPECT_EQ(e->line(), line_of(can_text, "bitrate: 0"));
  EXPECT_EQ(e->column(), 1);
  EXPECT_NE(e->found().find("a second time (first at line " +
                            std::to_string(line_of(can_text, "bitrate: 1000000")) + ", column 1)"),
            std::string::npos)
      << e->what();

  // Nested, in a flow mapping, and in every loader's own file.
  const auto nested =
      error_of(controller(), "safety: {velocity_factor: 1.1, velocity_factor: 9}\n");
  ASSERT_TRUE(nested);
  EXPECT_EQ(nested->key_path(), "safety.velocity_factor");
  EXPECT_EQ(nested->column(), 32);
  for (const Shipped& s : shipped()) {
    // The file's first top-level key, repeated at the end.
    std::string first_key_line;
    std::istringstream lines(s.text);
    for (std::string line; std::getline(lines, line);) {
      if (!line.empty() && line[0] != '#' && line[0] != ' ') {
        first_key_line = line.substr(0, line.find(':') + 1);
        break;
      }
    }
    const auto dup = error_of(s.load, s.text + "\n" + first_key_line + " {}\n");
    ASSERT_TRUE(dup) << s.name;
    EXPECT_EQ(dup->key_path(), first_key_line.substr(0, first_key_line.size() - 1)) << s.name;
    EXPECT_NE(dup->found().find("a second time"), std::string::npos) << dup->what();
  }
}

// The sections added later (kr210.yaml collision:, scene obstacles:) are read through the same
// reader, so they get the same strictness.
TEST(StrictYaml, NewSectionsAreAsStrict) {
  const std::string robot_text =
      replaced(read_text(default_robot_path()), "size_m: [1.189, 0.999, 0.331]}",
               "size_m: [1.189, 0.999, 0.331], size_m: [1, 1, 1]}");
  const auto dup = error_of(robot(), robot_text);
  ASSERT_TRUE(dup);
  EXPECT_EQ(dup->key_path(), "collision.links[0].size_m");
  EXPECT_EQ(dup->line(), line_of(robot_text, "{name: base_link, shape: box"));

  const std::string scene_text =
      replaced(read_text(KR210_SOURCE_DIR "/config/scene_obstacles.yaml"),
               "center: [0.9, 1.5, 1.0]", "center: [0.9, '1.5', 1.0]");
  const auto quoted =
      error_of([](const std::string& t) { (void)load_scene_from_string(t, "t.yaml"); }, scene_text);
  ASSERT_TRUE(quoted);
  EXPECT_EQ(quoted->key_path(), "obstacles[0].center[1]");
  EXPECT_NE(quoted->expected().find("without quotes"), std::string::npos) << quoted->what();
}

TEST(StrictYaml, SequenceOrMappingAsKeyNamesFileLineAndKey) {
  // The case: "yaml-cpp: error at line 109, column 3: bad conversion", no file, no key.
  const std::string text = replaced(read_text(default_robot_path()), "  friction_mu: 30",
                                    "  [a, b]: 1\n  friction_mu: 30");
  const auto e = error_of(robot(), text);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->file(), "t.yaml");
  EXPECT_EQ(e->key_path(), "gripper");
  EXPECT_EQ(e->line(), line_of(text, "[a, b]: 1"));
  EXPECT_EQ(e->column(), 3);
  EXPECT_NE(e->found().find("a sequence used as a key"), std::string::npos) << e->what();

  const auto map_key = error_of(controller(), "realtime:\n  {cpu: 1}: 2\n");
  ASSERT_TRUE(map_key);
  EXPECT_EQ(map_key->key_path(), "realtime");
  EXPECT_EQ(map_key->line(), 2);
  EXPECT_NE(map_key->found().find("a mapping used as a key"), std::string::npos);
  // Explicit complex keys too.
  const auto complex = error_of(controller(), "? [rate_hz]\n: 500\n");
  ASSERT_TRUE(complex);
  EXPECT_EQ(complex->line(), 1);
}

TEST(StrictYaml, SecondDocumentIsRefused) {
  const std::string text = "rate_hz: 500\n---\nrate_hz: 50\n";
  const auto e = error_of(controller(), text);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line(), 2);
  EXPECT_NE(e->found().find("a second YAML document"), std::string::npos) << e->what();
  // One explicit document is fine.
  EXPECT_EQ(load_controller_from_string("---\nrate_hz: 500\n", "t.yaml").rate_hz, 500.0);
  EXPECT_EQ(load_controller_from_string("rate_hz: 500\n...\n", "t.yaml").rate_hz, 500.0);
}

TEST(StrictYaml, QuotedNumbersAndBoolsAreRefusedQuotedStringsAccepted) {
  const std::string shipped_can = read_text(default_can_config_path());
  for (const std::string quoted : {"'1000000'", "\"1000000\""}) {
    const std::string text = replaced(shipped_can, "bitrate: 1000000", "bitrate: " + quoted);
    const auto e = error_of(can(), text);
    ASSERT_TRUE(e) << quoted;
    EXPECT_EQ(e->key_path(), "bitrate");
    EXPECT_EQ(e->line(), line_of(text, "bitrate: "));
    EXPECT_NE(e->found().find("quoted"), std::string::npos) << e->what();
    EXPECT_NE(e->expected().find("without quotes"), std::string::npos) << e->what();
  }
  const auto rate = error_of(controller(), "rate_hz: '500'\n");
  ASSERT_TRUE(rate);
  EXPECT_EQ(rate->key_path(), "rate_hz");
  const auto flag = error_of(controller(), "realtime: {lock_memory: \"true\"}\n");
  ASSERT_TRUE(flag);
  EXPECT_EQ(flag->key_path(), "realtime.lock_memory");
  const auto block = error_of(controller(), "rate_hz: |\n  500\n");
  ASSERT_TRUE(block);
  // Strings stay strings, quoted or not.
  EXPECT_EQ(
      parse_can_config(replaced(shipped_can, "interface: vcan0", "interface: 'vcan0'"), "t.yaml")
          .interface,
      "vcan0");
  EXPECT_EQ(load_controller_from_string("backend: \"can\"\n", "t").backend, "can");
  EXPECT_EQ(load_controller_from_string("backend: 'can'\n", "t").backend, "can");
}

TEST(StrictYaml, AmbiguousNumbersAreRefused) {
  // 010 is 8 to a YAML 1.1 reader (yaml-cpp read it so) and 10 to a YAML 1.2 one.
  const std::string text = replaced(read_text(default_can_config_path()), "{joint: 2, node_id: 2,",
                                    "{joint: 2, node_id: 010,");
  const auto e = error_of(can(), text);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key_path(), "nodes[1].node_id");
  EXPECT_NE(e->expected().find("leading 0"), std::string::npos) << e->what();
  EXPECT_EQ(error_of(controller(), "rate_hz: 0500\n")->key_path(), "rate_hz");
  EXPECT_EQ(error_of(controller(), "stats: {histogram_bin_us: 1_0}\n")->key_path(),
            "stats.histogram_bin_us");
  EXPECT_EQ(error_of(controller(), "realtime: {lock_memory: yes}\n")->key_path(),
            "realtime.lock_memory");
  // What stays: hex integers, signs, exponents, 0.x.
  EXPECT_EQ(
      load_controller_from_string("rate_hz: +5e2\nrealtime: {cpu: -1, fifo_priority: 0x10}\n", "t")
          .realtime.fifo_priority,
      16);
  EXPECT_EQ(load_controller_from_string("safety: {following_error_rad: 0.5}\n", "t")
                .safety.following_error_rad,
            0.5);
}

TEST(StrictYaml, SyntaxErrorsNameTheKeyBeingRead) {
  const std::string text =
      replaced(read_text(default_robot_path()), "  lower_deg: [-185,", "  lower_deg: [[-185,");
  const auto e = error_of(robot(), text);
  ASSERT_TRUE(e);
  EXPECT_NE(e->found().find("YAML syntax error"), std::string::npos);
  EXPECT_EQ(e->key_path().rfind("limits", 0), 0u) << e->what();
  const auto tab = error_of(controller(), "safety:\n\tvelocity_factor: 1\n");
  ASSERT_TRUE(tab);
  const auto alias = error_of(controller(), "rate_hz: *nothing\n");
  ASSERT_TRUE(alias);
  EXPECT_EQ(alias->line(), 1);
}

TEST(StrictYaml, AliasesStillWork) {
  const std::string text = replaced(
      replaced(read_text(default_can_config_path()), "gear_ratio: 147.0", "gear_ratio: &g 147.0"),
      "gear_ratio: 101.0, direction: -1", "gear_ratio: *g, direction: -1");
  EXPECT_EQ(parse_can_config(text, "t.yaml").nodes[3].gear_ratio, 147.0);
}

TEST(StrictYaml, DeepNestingIsRefusedAtTheLevelPastTheBound) {
  const std::string text = "safety: " + std::string(100, '[') + std::string(100, ']') + "\n";
  const auto e = error_of(controller(), text);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line(), 1);
  EXPECT_EQ(e->column(), 9 + kMaxConfigDepth - 1);
  EXPECT_NE(e->found().find("nested deeper than"), std::string::npos) << e->what();
}

// A file of unknown top-level keys fails at its first key while parsing, long before the rest
// is read into a tree: a bounded number of allocations instead of one or more per key.
TEST(StrictYaml, FileOfUnknownKeysFailsAtTheFirstWithBoundedAllocations) {
  std::string text;
  for (int i = 0; text.size() < kMaxConfigBytes - 32; ++i) {
    text += "junk_" + std::to_string(i) + ": value\n";
  }
  for (const Shipped& s : shipped()) {
    std::optional<ConfigError> e;
    std::size_t allocations = 0;
    {
      kr210::testing::AllocGuard guard;
      e = error_of(s.load, text);
      allocations = guard.allocations();
    }
    ASSERT_TRUE(e) << s.name;
    EXPECT_EQ(e->key_path(), "junk_0") << s.name;
    EXPECT_EQ(e->line(), 1);
    EXPECT_LT(allocations, 1000u) << s.name;  // YAML::Load: about 10 per key, 600k in all
  }
}

// Read at most kMaxConfigBytes + 1 bytes of a file: a 50 MB file is refused at the bound.
TEST(StrictYaml, FileOverTheBoundIsRefusedAfterReadingTheBound) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("kr210_big_" + std::to_string(::getpid()) + ".yaml");
  {
    std::ofstream out(path);
    const std::string line = "rate_hz: 500                                    # padding\n";
    for (std::size_t written = 0; written < 50'000'000; written += line.size()) {
      out << line;
    }
  }
  const std::size_t line_length =
      std::string("rate_hz: 500                                    # padding\n").size();
  std::optional<ConfigError> e;
  std::size_t allocations = 0;
  {
    kr210::testing::AllocGuard guard;
    try {
      (void)load_controller(path.string());
    } catch (const ConfigError& error) {
      e = error;
    }
    allocations = guard.allocations();
  }
  std::filesystem::remove(path);
  ASSERT_TRUE(e) << "a 50 MB file loaded";
  EXPECT_EQ(e->file(), path.string());
  EXPECT_NE(e->found().find("longer than 1048576 bytes"), std::string::npos) << e->what();
  // Located at byte 1 MiB.
  EXPECT_EQ(e->line(), static_cast<int>(kMaxConfigBytes / line_length) + 1);
  EXPECT_EQ(e->column(), static_cast<int>(kMaxConfigBytes % line_length) + 1);
  EXPECT_LT(allocations, 100u);
  // The same bound on text.
  const auto text_error = error_of(controller(), std::string(kMaxConfigBytes + 1, '#'));
  ASSERT_TRUE(text_error);
  EXPECT_EQ(text_error->column(), static_cast<int>(kMaxConfigBytes) + 1);
}

}  // namespace
}  // namespace kr210::config
