// Strict loader of config/can.yaml: the shipped file, and errors a user can act on.
#include "kr210/config/can.hpp"

#include "kr210/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

using kr210::config::CanConfig;
using kr210::config::ConfigError;
using kr210::config::parse_can_config;

namespace {

std::string shipped_text() {
  std::ifstream in(kr210::config::default_can_config_path());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The shipped file with one substring replaced (the substring must exist).
std::string with(const std::string& from, const std::string& to) {
  std::string text = shipped_text();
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
  std::string text = shipped_text();
  text = text.substr(0, text.rfind("  - {joint: 6"));
  EXPECT_THROW((void)parse_can_config(text, "can.yaml"), ConfigError);
}
