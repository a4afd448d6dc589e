#include "kr210/config/rsi.hpp"

#include "kr210/config/paths.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <string_view>

namespace kr210::config {
namespace {

constexpr std::string_view kRsiKeys[] = {
    "listen",   "sentype",      "cycle_ms",          "ak_reference",
    "axiscorr", "missed_cycle", "silence_timeout_s", "first_packet_timeout_s",
    "kuka_axes"};

std::array<double, 6> six(const YamlNode& node, double min, double max) {
  std::array<double, 6> out{};
  const auto items = node.items(6);
  for (std::size_t i = 0; i < 6; ++i) {
    out[i] = items[i].as_double(min, max);
  }
  return out;
}

RsiConfig read_rsi(const YamlNode& root) {
  root.expect_keys(std::span<const std::string_view>(kRsiKeys));
  RsiConfig c;
  const YamlNode listen = root["listen"];
  listen.expect_keys({"address", "port"});
  c.listen_address = listen["address"].as_string();
  c.listen_port = static_cast<int>(listen["port"].as_int(1, 65535));
  const YamlNode sentype = root["sentype"];
  c.sentype = sentype.as_string();
  if (c.sentype.empty() || c.sentype.size() > 32 ||
      c.sentype.find_first_not_of(
          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-.") !=
          std::string::npos) {
    sentype.fail("'" + c.sentype + "'", "1 to 32 letters, digits, '_', '-' or '.'");
  }
  const YamlNode cycle = root["cycle_ms"];
  c.cycle_ms = static_cast<int>(cycle.as_int());
  if (c.cycle_ms != 4 && c.cycle_ms != 12) {
    cycle.fail(std::to_string(c.cycle_ms), "4 (RSI_ON #IPO_FAST) or 12 (#IPO)");
  }
  c.reference = root["ak_reference"].as_choice({"aspos", "aipos"}) == "aipos" ? RsiReference::aipos
                                                                              : RsiReference::aspos;
  const YamlNode corr = root["axiscorr"];
  corr.expect_keys({"lower_deg", "upper_deg"});
  c.axiscorr_lower_deg = six(corr["lower_deg"], -360.0, 0.0);
  c.axiscorr_upper_deg = six(corr["upper_deg"], 0.0, 360.0);
  const YamlNode missed = root["missed_cycle"];
  missed.expect_keys({"policy", "max_consecutive"});
  c.missed_cycle = missed["policy"].as_choice({"count", "fault"}) == "fault"
                       ? RsiMissedCycle::fault
                       : RsiMissedCycle::count;
  c.max_missed_consecutive = static_cast<int>(missed["max_consecutive"].as_int(1, 1000));
  c.silence_timeout_s = root["silence_timeout_s"].as_double(0.008, 10.0);
  c.first_packet_timeout_s = root["first_packet_timeout_s"].as_double(0.1, 600.0);
  const YamlNode axes = root["kuka_axes"];
  axes.expect_keys({"sign", "offset_deg"});
  const auto signs = axes["sign"].items(6);
  for (std::size_t i = 0; i < 6; ++i) {
    const std::int64_t s = signs[i].as_int(-1, 1);
    if (s == 0) {
      signs[i].fail("0", "1 or -1");
    }
    c.axes.sign[i] = static_cast<double>(s);
  }
  c.axes.offset_deg = six(axes["offset_deg"], -360.0, 360.0);
  return c;
}

}  // namespace

RsiConfig load_rsi_config(const std::string& path) {
  return read_rsi(YamlNode::load_file(path, std::span<const std::string_view>(kRsiKeys)));
}

RsiConfig parse_rsi_config(const std::string& text, const std::string& name) {
  return read_rsi(YamlNode::load_string(text, name, std::span<const std::string_view>(kRsiKeys)));
}

std::string default_rsi_config_path() {
  return default_config_dir() + "/rsi.yaml";
}

}  // namespace kr210::config
