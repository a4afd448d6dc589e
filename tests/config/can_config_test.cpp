// Strict loader of config/can.yaml: the shipped file, and errors a user can act on.
#include "kr210/config/can.hpp"

#include "kr210/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include "config_text.hpp"

#include <fstream>
#include <sstream>
#include <string>

using kr210::config::CanConfig;
using kr210::config::ConfigError;
using kr210::config::parse_can_config;

namespace {

using kr210::config::test::read_text;

std::string shipped_can_text() {
  return read_text(kr210::config::default_can_config_path());
}

// The shipped file with one substring replaced (the substring must exist).
std::string with(const std::string& from, const std::string& to) {
  std::string text = shipped_can_text();
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) {
    text.replace(pos, from.size(), to);
  }
  return text;
}

ConfigError error_of(const std::string& text) {
  try {
    (void)parse_can_config(text, "can.yaml");
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError";
  return ConfigError("", "", 0, 0, "", "");
}

}  // namespace

TEST(CanConfig, ShippedFileLoads) {
  const CanConfig c = kr210::config::load_can_config(kr210::config::default_can_config_path());
  EXPECT_EQ(c.interface, "vcan0");
  EXPECT_DOUBLE_EQ(c.rate_hz, 250.0);
  EXPECT_EQ(c.bitrate, 1'000'000);
  EXPECT_FALSE(c.fd);
  ASSERT_EQ(c.rpdo.size(), 1u);
  ASSERT_EQ(c.rpdo[0].entries.size(), 2u);
  EXPECT_EQ(c.rpdo[0].entries[0].index, 0x6040);
  EXPECT_EQ(c.rpdo[0].entries[1].index, 0x607A);
  EXPECT_EQ(c.rpdo[0].entries[1].bits, 32);
  EXPECT_EQ(c.rpdo[0].byte_length(), 6u);
  ASSERT_EQ(c.tpdo.size(), 2u);
  EXPECT_EQ(c.tpdo[1].entries[0].index, 0x606C);
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(c.nodes[static_cast<std::size_t>(j)].joint, j + 1);
    EXPECT_EQ(c.nodes[static_cast<std::size_t>(j)].node_id, j + 1);
  }
  EXPECT_EQ(c.nodes[3].direction, -1);
  EXPECT_DOUBLE_EQ(c.nodes[5].gear_ratio, 72.0);
}

TEST(CanConfig, UnknownKeyNamesTheLine) {
  const ConfigError e = error_of(with("rate_hz: 250", "rate_hx: 250"));
  EXPECT_EQ(e.line(), 6);
  EXPECT_NE(std::string(e.what()).find("rate_hz"), std::string::npos) << e.what();
}

TEST(CanConfig, RejectsBadValues) {
  EXPECT_NE(error_of(with("bits: 32}   # target", "bits: 24}   # target")).expected().find("8, 16"),
            std::string::npos);
  EXPECT_EQ(error_of(with("joint: 2, node_id: 2", "joint: 2, node_id: 1")).key_path(),
            "nodes[1].node_id");
  EXPECT_NE(error_of(with("joint: 6", "joint: 5")).expected().find("once"), std::string::npos);
  EXPECT_NE(error_of(with("heartbeat_consumer_ms: 300", "heartbeat_consumer_ms: 100"))
                .expected()
                .find("more than"),
            std::string::npos);
  EXPECT_NE(error_of(with("direction: 1, zero_offset_counts: 0}\n  - {joint: 2",
                          "direction: 0, zero_offset_counts: 0}\n  - {joint: 2"))
                .expected()
                .find("1 or -1"),
            std::string::npos);
  (void)error_of(with("zero_offset_counts: 0}\n  - {joint: 2",
                      "zero_offset_counts: 2147483648}\n  - {joint: 2"));
  (void)error_of(with("transmission_type: 1\n      entries:\n        - {index: 0x6040",
                      "transmission_type: 250\n      entries:\n        - {index: 0x6040"));
  // 16 + 32 + 32 bits do not fit a classical frame.
  const ConfigError too_long = error_of(
      with("- {index: 0x6064, sub: 0, bits: 32}   # position actual [counts]",
           "- {index: 0x6064, sub: 0, bits: 32}\n        - {index: 0x606C, sub: 0, bits: 32}"));
  EXPECT_NE(too_long.expected().find("64 bits"), std::string::npos) << too_long.what();
}

TEST(CanConfig, FdAllowsLongerPdos) {
  const std::string text = with("fd: false", "fd: true");
  std::string fd_long = text;
  const std::string from = "- {index: 0x6064, sub: 0, bits: 32}   # position actual [counts]";
  fd_long.replace(
      fd_long.find(from), from.size(),
      "- {index: 0x6064, sub: 0, bits: 32}\n        - {index: 0x606C, sub: 0, bits: 32}");
  const CanConfig c = parse_can_config(fd_long, "can.yaml");
  EXPECT_TRUE(c.fd);
  EXPECT_EQ(c.fd_data_bitrate, 5'000'000);
  EXPECT_EQ(c.tpdo[0].byte_length(), 10u);
}

TEST(CanConfig, NeedsSixNodes) {
  std::string text = shipped_can_text();
  text = text.substr(0, text.rfind("  - {joint: 6"));
  EXPECT_THROW((void)parse_can_config(text, "can.yaml"), ConfigError);
}

TEST(CanConfig, ShippedFileHasTheSafetyLayer) {
  const CanConfig c = kr210::config::load_can_config(kr210::config::default_can_config_path());
  ASSERT_TRUE(c.following_error_window_counts.has_value());
  EXPECT_EQ(*c.following_error_window_counts, 2'000'000u);
  EXPECT_EQ(c.following_error_timeout_ms, 100);
  EXPECT_TRUE(c.software_position_limits);
  EXPECT_EQ(c.sto_input_mask, 0x8u);
  EXPECT_FALSE(c.hold_with_brake);
  for (const auto& n : c.nodes) {
    EXPECT_EQ(n.homing.kind, kr210::config::CanHomingKind::none);
    EXPECT_EQ(n.brake.mode, kr210::config::CanBrakeMode::none);
    EXPECT_FALSE(n.identity.any());
  }
}

namespace {
// Joint 2's entry of the shipped file, with extra keys.
std::string node2_with(const std::string& keys) {
  return with(
      "{joint: 2, node_id: 2, counts_per_motor_turn: 1048576, gear_ratio: 160.0, "
      "direction: 1, zero_offset_counts: 0}",
      "{joint: 2, node_id: 2, counts_per_motor_turn: 1048576, gear_ratio: 160.0, "
      "direction: 1, zero_offset_counts: 0, " +
          keys + "}");
}
}  // namespace

TEST(CanConfig, ReadsIdentityHomingBrakeAndSdoLists) {
  const std::string text = node2_with(
      "identity: {vendor_id: 0x4B523231, product_code: 0x210, revision_min: 2, revision_max: 5}, "
      "homing: {method: 37, offset_counts: -100, timeout_ms: 2000}, "
      "brake: {mode: drive, release_ms: 120, engage_ms: 80}, "
      "sdo: [{index: 0x2001, sub: 0, type: i16, value: -5}]");
  const std::string all = "sdo:\n  - {index: 0x2000, sub: 1, type: u32, value: 0xDEADBEEF}\npdo:";
  std::string t = text;
  t.replace(t.find("\npdo:"), 5, "\n" + all);
  const CanConfig c = parse_can_config(t, "can.yaml");
  const auto& n = c.nodes[1];
  EXPECT_EQ(*n.identity.vendor_id, 0x4B523231u);
  EXPECT_EQ(*n.identity.product_code, 0x210u);
  EXPECT_EQ(*n.identity.revision_min, 2u);
  EXPECT_EQ(*n.identity.revision_max, 5u);
  EXPECT_EQ(n.homing.kind, kr210::config::CanHomingKind::cia402);
  EXPECT_EQ(n.homing.method, 37);
  EXPECT_EQ(n.homing.offset_counts, -100);
  EXPECT_EQ(n.homing.timeout_ms, 2000);
  EXPECT_FALSE(n.homing.on_start_up);
  EXPECT_EQ(n.brake.mode, kr210::config::CanBrakeMode::drive);
  EXPECT_EQ(n.brake.release_ms, 120);
  EXPECT_EQ(n.brake.engage_ms, 80);
  ASSERT_EQ(n.sdo.size(), 1u);
  EXPECT_EQ(n.sdo[0].index, 0x2001);
  EXPECT_EQ(n.sdo[0].type, kr210::config::CanSdoType::i16);
  EXPECT_EQ(n.sdo[0].value, -5);
  EXPECT_EQ(n.sdo[0].raw(), 0xFFFBu);
  ASSERT_EQ(c.sdo.size(), 1u);
  EXPECT_EQ(c.sdo[0].raw(), 0xDEADBEEFu);
  EXPECT_EQ(c.sdo[0].sub, 1);
  EXPECT_TRUE(c.nodes[0].sdo.empty());
}

TEST(CanConfig, RefusesBadCommissioningValues) {
  // A value outside its type, an unknown type, an object the master owns, a PDO object.
  EXPECT_NE(error_of(node2_with("sdo: [{index: 0x2001, sub: 0, type: u8, value: 256}]"))
                .expected()
                .find("255"),
            std::string::npos);
  EXPECT_EQ(error_of(node2_with("sdo: [{index: 0x2001, sub: 0, type: u9, value: 1}]")).key_path(),
            "nodes[1].sdo[0].type");
  EXPECT_NE(error_of(node2_with("sdo: [{index: 0x6065, sub: 0, type: u32, value: 1}]"))
                .expected()
                .find("following_error_window_counts"),
            std::string::npos);
  EXPECT_NE(error_of(node2_with("sdo: [{index: 0x1A00, sub: 0, type: u8, value: 0}]"))
                .expected()
                .find("pdo"),
            std::string::npos);
  EXPECT_EQ(error_of(node2_with("sdo: [{index: 0x2001, sub: 0, typ: u8, value: 1}]")).key_path(),
            "nodes[1].sdo[0].typ");
  // Identity: empty, a range the wrong way round.
  (void)error_of(node2_with("identity: {}"));
  EXPECT_NE(error_of(node2_with("identity: {revision_min: 5, revision_max: 2}"))
                .expected()
                .find("revision_min"),
            std::string::npos);
  // Homing: unknown method, a moving method without speeds, a word other than none.
  EXPECT_NE(error_of(node2_with("homing: {method: 36}")).expected().find("35 or 37"),
            std::string::npos);
  EXPECT_EQ(error_of(node2_with("homing: {method: 17}")).key_path(),
            "nodes[1].homing.speed_switch");
  (void)error_of(node2_with("homing: absolute"));
  EXPECT_EQ(error_of(node2_with("brake: {mode: on}")).key_path(), "nodes[1].brake.mode");
  const ConfigError e = error_of(with("sto_input_mask: 0x00000008", "sto_input_mask: -1"));
  EXPECT_GT(e.line(), 20);
}

TEST(CanConfig, HomingNoneIsTheDefaultAndCanBeSaid) {
  const CanConfig c = parse_can_config(node2_with("homing: none"), "can.yaml");
  EXPECT_EQ(c.nodes[1].homing.kind, kr210::config::CanHomingKind::none);
}

namespace {
// The shipped file with RPDO2 carrying 0x60FE sub 1 (the master's brake output).
std::string with_brake_output(std::string text) {
  const std::string rpdo1_end =
      "        - {index: 0x607A, sub: 0, bits: 32}   # target position [counts]\n";
  const auto at = text.find(rpdo1_end);
  EXPECT_NE(at, std::string::npos);
  text.insert(at + rpdo1_end.size(),
              "    - number: 2\n      transmission_type: 1\n      entries:\n"
              "        - {index: 0x60FE, sub: 1, bits: 32}\n");
  return text;
}
std::string hold(const std::string& text, const std::string& hold_after) {
  std::string t = text;
  const std::string from = "hold_with_brake: false";
  t.replace(t.find(from), from.size(), "hold_with_brake: true");
  const std::string after = "hold_after_s: 2.0";
  t.replace(t.find(after), after.size(), hold_after);
  return t;
}
}  // namespace

TEST(CanConfig, MasterManagedBrakesNeedTheirOutputMappedAndAreRead) {
  // Without 0x60FE sub 1 in an RPDO the master cannot work the brake from the cycle.
  const ConfigError unmapped = error_of(node2_with("brake: {mode: master, release_ms: 150}"));
  EXPECT_EQ(unmapped.key_path(), "nodes[1].brake.mode");
  EXPECT_NE(unmapped.expected().find("0x60FE sub 1"), std::string::npos) << unmapped.what();
  const CanConfig c = parse_can_config(
      with_brake_output(node2_with("brake: {mode: master, release_ms: 150, engage_ms: 90}")),
      "can.yaml");
  EXPECT_EQ(c.nodes[1].brake.mode, kr210::config::CanBrakeMode::master);
  EXPECT_EQ(c.nodes[1].brake.release_ms, 150);
  EXPECT_EQ(c.nodes[1].brake.engage_ms, 90);
  ASSERT_EQ(c.rpdo.size(), 2u);
  EXPECT_EQ(c.rpdo[1].entries[0].index, 0x60FE);
  EXPECT_EQ(
      error_of(with_brake_output(node2_with("brake: {mode: master, engage_ms: 10001}"))).key_path(),
      "nodes[1].brake.engage_ms");
}

TEST(CanConfig, HoldWithBrakeNeedsABrakeAndAStandstillTimeInRange) {
  const std::string braked =
      with_brake_output(node2_with("brake: {mode: master, release_ms: 100, engage_ms: 100}"));
  const CanConfig c = parse_can_config(hold(braked, "hold_after_s: 0.5"), "can.yaml");
  EXPECT_TRUE(c.hold_with_brake);
  EXPECT_DOUBLE_EQ(c.hold_after_s, 0.5);
  // The standstill time: in range, and given (not silently defaulted).
  const ConfigError low = error_of(hold(braked, "hold_after_s: 0.05"));
  EXPECT_EQ(low.key_path(), "hold_after_s");
  EXPECT_NE(std::string(low.what()).find("0.05"), std::string::npos) << low.what();
  EXPECT_EQ(error_of(hold(braked, "hold_after_s: 4000")).key_path(), "hold_after_s");
  EXPECT_EQ(error_of(hold(braked, "hold_after_s: soon")).key_path(), "hold_after_s");
  const ConfigError missing = error_of(hold(braked, ""));
  EXPECT_EQ(missing.key_path(), "hold_with_brake");
  EXPECT_NE(missing.expected().find("hold_after_s"), std::string::npos) << missing.what();
  // No joint with a brake: nothing could hold the arm.
  const ConfigError none = error_of(hold(shipped_can_text(), "hold_after_s: 1.0"));
  EXPECT_EQ(none.key_path(), "hold_with_brake");
  EXPECT_NE(none.expected().find("brake"), std::string::npos);
  // A drive-managed brake is enough.
  EXPECT_TRUE(
      parse_can_config(hold(node2_with("brake: {mode: drive, release_ms: 80}"), "hold_after_s: 3"),
                       "can.yaml")
          .hold_with_brake);
}
