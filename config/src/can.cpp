// Strict loader of config/can.yaml.
#include "kr210/config/can.hpp"
#include "kr210/config/paths.hpp"

#include "kr210/config/yaml_reader.hpp"

#include <cmath>
#include <set>
#include <sstream>

namespace kr210::config {
namespace {

constexpr std::int64_t kInt32Min = -2147483648LL;
constexpr std::int64_t kInt32Max = 2147483647LL;

// CiA 402 objects the master maps, with their size [bits] and the direction they may travel
// (true: drive -> master, a TPDO). A drive refuses a mapping of the wrong length or direction
// (SDO abort 0x06040041) at bring-up; the loader says so first, with the line.
struct KnownObject {
  std::uint16_t index;
  std::uint8_t bits;
  bool transmit;
  const char* name;
};
constexpr KnownObject kKnownObjects[] = {
    {0x6040, 16, false, "controlword"},     {0x6041, 16, true, "statusword"},
    {0x603F, 16, true, "error code"},       {0x6061, 8, true, "modes of operation display"},
    {0x6064, 32, true, "position actual"},  {0x606C, 32, true, "velocity actual"},
    {0x607A, 32, false, "target position"}, {0x60FF, 32, false, "target velocity"},
};

std::string hex4(std::uint16_t v) {
  std::ostringstream out;
  out << "0x" << std::hex << std::uppercase << v;
  return out.str();
}

void check_known_object(const YamlNode& item, const CanPdoEntry& e, bool transmit) {
  for (const KnownObject& k : kKnownObjects) {
    if (k.index != e.index || e.sub != 0) {
      continue;
    }
    if (k.bits != e.bits) {
      item["bits"].fail(std::to_string(e.bits) + " bits for " + hex4(e.index) + " (" + k.name + ")",
                        std::to_string(k.bits) + " bits, the size of " + k.name);
    }
    if (k.transmit != transmit) {
      item["index"].fail(hex4(e.index) + " (" + k.name + ") in a " + (transmit ? "TPDO" : "RPDO"),
                         std::string(k.name) + " only in a" + (k.transmit ? " TPDO" : "n RPDO") +
                             " (" + (k.transmit ? "drive -> master" : "master -> drive") + ")");
    }
  }
}

CanPdoConfig read_pdo(const YamlNode& node, bool fd, bool transmit) {
  node.expect_keys({"number", "transmission_type", "entries"});
  CanPdoConfig pdo;
  pdo.number = static_cast<int>(node["number"].as_int(1, 4));
  const YamlNode tt = node["transmission_type"];
  pdo.transmission_type = static_cast<int>(tt.as_int(1, 255));
  if (pdo.transmission_type > 240 && pdo.transmission_type < 254) {
    tt.fail(tt.text(), "1..240 (synchronous, every n-th SYNC) or 254/255 (event driven)");
  }
  const YamlNode entries = node["entries"];
  const auto items = entries.items();
  const std::size_t max_entries = fd ? 16 : 8;
  if (items.empty() || items.size() > max_entries) {
    entries.fail(std::to_string(items.size()) + " entries",
                 "1.." + std::to_string(max_entries) + " mapped objects");
  }
  std::size_t bits = 0;
  for (const YamlNode& item : items) {
    item.expect_keys({"index", "sub", "bits"});
    CanPdoEntry e;
    e.index = static_cast<std::uint16_t>(item["index"].as_int(0x1000, 0xFFFF));
    e.sub = static_cast<std::uint8_t>(item["sub"].as_int(0, 255));
    const YamlNode b = item["bits"];
    const auto value = b.as_int(8, 32);
    if (value != 8 && value != 16 && value != 32) {
      b.fail(b.text(), "8, 16 or 32");
    }
    e.bits = static_cast<std::uint8_t>(value);
    check_known_object(item, e, transmit);
    bits += e.bits;
    pdo.entries.push_back(e);
  }
  const std::size_t max_bits = fd ? 64 * 8 : 8 * 8;
  if (bits > max_bits) {
    entries.fail(std::to_string(bits) + " bits", "at most " + std::to_string(max_bits) + " bits (" +
                                                     (fd ? "CAN FD" : "classical") + " frame)");
  }
  return pdo;
}

// The objects the cyclic exchange cannot run without, each mapped exactly once in `pdos`.
void check_required_objects(const YamlNode& node, const std::vector<CanPdoConfig>& pdos,
                            bool transmit) {
  const std::uint16_t required[2] = {transmit ? std::uint16_t{0x6041} : std::uint16_t{0x6040},
                                     transmit ? std::uint16_t{0x6064} : std::uint16_t{0x607A}};
  const char* names[2] = {transmit ? "statusword" : "controlword",
                          transmit ? "position actual" : "target position"};
  for (int r = 0; r < 2; ++r) {
    int count = 0;
    for (const CanPdoConfig& pdo : pdos) {
      for (const CanPdoEntry& e : pdo.entries) {
        count += e.index == required[r] && e.sub == 0 ? 1 : 0;
      }
    }
    if (count != 1) {
      node.fail(
          hex4(required[r]) + " (" + names[r] + ") mapped " + std::to_string(count) + " times",
          hex4(required[r]) + " sub 0 mapped exactly once in the " +
              (transmit ? "TPDOs" : "RPDOs") + " (the cyclic exchange needs it)");
    }
  }
}

std::vector<CanPdoConfig> read_pdos(const YamlNode& node, bool fd, bool transmit) {
  const auto items = node.items();
  if (items.empty() || items.size() > 4) {
    node.fail(std::to_string(items.size()) + " PDOs", "1..4 PDOs");
  }
  std::vector<CanPdoConfig> out;
  std::set<int> numbers;
  for (const YamlNode& item : items) {
    out.push_back(read_pdo(item, fd, transmit));
    if (!numbers.insert(out.back().number).second) {
      item["number"].fail(std::to_string(out.back().number), "each PDO number once");
    }
  }
  check_required_objects(node, out, transmit);
  return out;
}

CanNodeConfig read_node(const YamlNode& node) {
  node.expect_keys({"joint", "node_id", "counts_per_motor_turn", "gear_ratio", "direction",
                    "zero_offset_counts"});
  CanNodeConfig n;
  n.joint = static_cast<int>(node["joint"].as_int(1, kCanJoints));
  n.node_id = static_cast<int>(node["node_id"].as_int(1, 127));
  n.counts_per_motor_turn = node["counts_per_motor_turn"].as_double(1.0, 1e9);
  n.gear_ratio = node["gear_ratio"].as_double(1e-3, 1e5);
  const YamlNode dir = node["direction"];
  n.direction = static_cast<int>(dir.as_int(-1, 1));
  if (n.direction == 0) {
    dir.fail("0", "1 or -1");
  }
  n.zero_offset_counts = node["zero_offset_counts"].as_int(kInt32Min, kInt32Max);
  return n;
}

// The top-level keys: checked while parsing (a file of unknown keys fails at its first line) and
// again by expect_keys.
constexpr std::string_view kCanKeys[] = {"interface",
                                         "rate_hz",
                                         "bitrate",
                                         "fd",
                                         "fd_data_bitrate",
                                         "heartbeat_producer_ms",
                                         "heartbeat_consumer_ms",
                                         "tpdo_timeout_cycles",
                                         "sdo_timeout_ms",
                                         "transition_timeout_ms",
                                         "sdo_attempts",
                                         "master_node_id",
                                         "master_heartbeat_ms",
                                         "drive_heartbeat_consumer_ms",
                                         "abort_connection_option",
                                         "quick_stop_option",
                                         "fault_reset_at_startup",
                                         "pdo",
                                         "nodes"};

CanConfig read_can(const YamlNode& root) {
  root.expect_keys(kCanKeys);
  CanConfig c;
  const YamlNode iface = root["interface"];
  c.interface = iface.as_string();
  if (c.interface.empty() || c.interface.size() > 15) {
    iface.fail("'" + c.interface + "'", "a network interface name of 1..15 characters");
  }
  const YamlNode rate = root["rate_hz"];
  c.rate_hz = rate.as_double(1.0, 4000.0);
  if (!interpolation_period(c.rate_hz)) {
    std::ostringstream found;
    found << rate.text() << " (a period of " << 1e6 / c.rate_hz << " us)";
    rate.fail(
        found.str(),
        "a rate whose period 0x60C2 can express: 1..255 x 10^-3..10^-6 s (e.g. 250 Hz = 4 ms, "
        "400 Hz = 2.5 ms, 1000 Hz = 1 ms; 333 Hz is 3.003 ms and is not)");
  }
  c.bitrate = root["bitrate"].as_int(10'000, 1'000'000);
  c.fd = root["fd"].as_bool();
  if (auto v = root.get("fd_data_bitrate")) {
    c.fd_data_bitrate = v->as_int(c.bitrate, 8'000'000);
  } else if (c.fd) {
    root["fd_data_bitrate"];  // throws: required with fd
  }
  c.heartbeat_producer_ms = static_cast<int>(root["heartbeat_producer_ms"].as_int(0, 65535));
  const YamlNode consumer = root["heartbeat_consumer_ms"];
  c.heartbeat_consumer_ms = static_cast<int>(consumer.as_int(0, 65535));
  if (c.heartbeat_producer_ms > 0 && c.heartbeat_consumer_ms > 0 &&
      c.heartbeat_consumer_ms <= c.heartbeat_producer_ms) {
    consumer.fail(consumer.text(), "more than heartbeat_producer_ms (" +
                                       std::to_string(c.heartbeat_producer_ms) +
                                       "), e.g. 2 to 3 times it");
  }
  c.tpdo_timeout_cycles = static_cast<int>(root["tpdo_timeout_cycles"].as_int(1, 1000));
  c.sdo_timeout_ms = static_cast<int>(root["sdo_timeout_ms"].as_int(1, 10'000));
  c.transition_timeout_ms = static_cast<int>(root["transition_timeout_ms"].as_int(1, 60'000));
  // The fail-safe keys are optional (older files keep loading); config/can.yaml sets them all.
  if (auto v = root.get("sdo_attempts")) {
    c.sdo_attempts = static_cast<int>(v->as_int(1, 20));
  }
  if (auto v = root.get("master_node_id")) {
    c.master_node_id = static_cast<int>(v->as_int(1, 127));
  }
  if (auto v = root.get("master_heartbeat_ms")) {
    c.master_heartbeat_ms = static_cast<int>(v->as_int(0, 65535));
  }
  if (auto v = root.get("drive_heartbeat_consumer_ms")) {
    c.drive_heartbeat_consumer_ms = static_cast<int>(v->as_int(0, 65535));
    if (c.master_heartbeat_ms > 0 && c.drive_heartbeat_consumer_ms > 0 &&
        c.drive_heartbeat_consumer_ms <= c.master_heartbeat_ms) {
      v->fail(v->text(), "more than master_heartbeat_ms (" + std::to_string(c.master_heartbeat_ms) +
                             "), e.g. 2 to 3 times it");
    }
  }
  if (auto v = root.get("abort_connection_option")) {
    c.abort_connection_option = static_cast<int>(v->as_int(0, 3));
  }
  if (auto v = root.get("quick_stop_option")) {
    c.quick_stop_option = static_cast<int>(v->as_int(0, 6));
    if (c.quick_stop_option == 3 || c.quick_stop_option == 4) {
      v->fail(v->text(), "0, 1, 2, 5 or 6 (3 and 4 are torque ramps, not emulated or used)");
    }
  }
  if (auto v = root.get("fault_reset_at_startup")) {
    c.fault_reset_at_startup = v->as_bool();
  }

  const YamlNode pdo = root["pdo"];
  pdo.expect_keys({"rpdo", "tpdo"});
  c.rpdo = read_pdos(pdo["rpdo"], c.fd, false);
  c.tpdo = read_pdos(pdo["tpdo"], c.fd, true);

  const YamlNode nodes = root["nodes"];
  const auto items = nodes.items(kCanJoints);
  std::set<int> joints;
  std::set<int> ids;
  for (const YamlNode& item : items) {
    const CanNodeConfig n = read_node(item);
    if (!joints.insert(n.joint).second) {
      item["joint"].fail(std::to_string(n.joint), "each joint 1..6 once");
    }
    if (!ids.insert(n.node_id).second) {
      item["node_id"].fail(std::to_string(n.node_id), "a node id no other drive uses");
    }
    c.nodes[static_cast<std::size_t>(n.joint - 1)] = n;
  }
  if (ids.count(c.master_node_id) != 0) {
    const std::string found = "master node id " + std::to_string(c.master_node_id);
    if (auto v = root.get("master_node_id")) {
      v->fail(found, "a node id no drive uses");
    }
    nodes.fail(found + " (the default) used by a drive", "drive node ids other than it");
  }
  return c;
}

}  // namespace

std::optional<InterpolationPeriod> interpolation_period(double rate_hz) noexcept {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) {
    return std::nullopt;
  }
  const double period_s = 1.0 / rate_hz;
  double scale = 1e3;
  for (int exponent = -3; exponent >= -6; --exponent, scale *= 10.0) {
    const double v = period_s * scale;
    const double r = std::round(v);
    if (r >= 1.0 && r <= 255.0 && std::abs(v - r) < 1e-6 * r) {
      return InterpolationPeriod{static_cast<std::uint8_t>(r), static_cast<std::int8_t>(exponent)};
    }
  }
  return std::nullopt;
}

std::size_t CanPdoConfig::byte_length() const noexcept {
  std::size_t bits = 0;
  for (const CanPdoEntry& e : entries) {
    bits += e.bits;
  }
  return (bits + 7) / 8;
}

CanConfig load_can_config(const std::string& path) {
  return read_can(YamlNode::load_file(path, kCanKeys));
}

CanConfig parse_can_config(const std::string& text, const std::string& name) {
  return read_can(YamlNode::load_string(text, name, kCanKeys));
}

std::string default_can_config_path() {
  return default_config_dir() + "/can.yaml";
}

}  // namespace kr210::config
