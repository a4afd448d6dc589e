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

struct SdoTypeInfo {
  std::string_view name;
  CanSdoType type;
  std::int64_t min;
  std::int64_t max;
};
constexpr SdoTypeInfo kSdoTypes[] = {
    {"u8", CanSdoType::u8, 0, 0xFF},           {"u16", CanSdoType::u16, 0, 0xFFFF},
    {"u32", CanSdoType::u32, 0, 0xFFFFFFFFLL}, {"i8", CanSdoType::i8, -128, 127},
    {"i16", CanSdoType::i16, -32768, 32767},   {"i32", CanSdoType::i32, kInt32Min, kInt32Max},
};

// Objects the master writes itself: a set-up list entry for one of them would be overwritten or
// would fight the bring-up, so it is refused with the key that sets it.
struct OwnedObject {
  std::uint16_t index;
  const char* by;
};
constexpr OwnedObject kOwnedObjects[] = {
    {0x1016, "drive_heartbeat_consumer_ms"},
    {0x1017, "heartbeat_producer_ms"},
    {0x6007, "abort_connection_option"},
    {0x605A, "quick_stop_option"},
    {0x6040, "the CiA 402 state machine (controlword)"},
    {0x6060, "the master (mode 8, CSP; 6 while homing)"},
    {0x607D, "software_position_limits (from the joint limits)"},
    {0x6065, "following_error_window_counts"},
    {0x6066, "following_error_timeout_ms"},
    {0x6098, "homing.method"},
    {0x6099, "homing.speed_switch / speed_zero"},
    {0x609A, "homing.acceleration"},
    {0x607C, "homing.offset_counts"},
    {0x60C2, "rate_hz"},
};

std::vector<CanSdoWrite> read_sdo_list(const YamlNode& node) {
  std::vector<CanSdoWrite> out;
  for (const YamlNode& item : node.items()) {
    item.expect_keys({"index", "sub", "type", "value"});
    CanSdoWrite w;
    w.index = static_cast<std::uint16_t>(item["index"].as_int(0x1000, 0xFFFF));
    w.sub = static_cast<std::uint8_t>(item["sub"].as_int(0, 255));
    const YamlNode t = item["type"];
    const std::string type = t.as_choice({"u8", "u16", "u32", "i8", "i16", "i32"});
    const SdoTypeInfo* info = nullptr;
    for (const SdoTypeInfo& k : kSdoTypes) {
      if (k.name == type) {
        info = &k;
      }
    }
    w.type = info->type;
    w.value = item["value"].as_int(info->min, info->max);
    w.line = item.line();
    const bool pdo =
        (w.index >= 0x1400 && w.index <= 0x1403) || (w.index >= 0x1600 && w.index <= 0x1603) ||
        (w.index >= 0x1800 && w.index <= 0x1803) || (w.index >= 0x1A00 && w.index <= 0x1A03);
    if (pdo) {
      item["index"].fail(hex4(w.index) + " (a PDO object)",
                         "an object the PDO mapping under `pdo:` does not set");
    }
    for (const OwnedObject& o : kOwnedObjects) {
      if (o.index == w.index) {
        item["index"].fail(hex4(w.index),
                           std::string("an object the master does not write itself (") + o.by +
                               " sets " + hex4(w.index) + ")");
      }
    }
    out.push_back(w);
  }
  return out;
}

std::uint32_t read_u32(const YamlNode& n) {
  return static_cast<std::uint32_t>(n.as_int(0, 0xFFFFFFFFLL));
}

CanIdentity read_identity(const YamlNode& node) {
  node.expect_keys({"vendor_id", "product_code", "revision_min", "revision_max"});
  CanIdentity id;
  if (auto v = node.get("vendor_id")) {
    id.vendor_id = read_u32(*v);
  }
  if (auto v = node.get("product_code")) {
    id.product_code = read_u32(*v);
  }
  if (auto v = node.get("revision_min")) {
    id.revision_min = read_u32(*v);
  }
  if (auto v = node.get("revision_max")) {
    id.revision_max = read_u32(*v);
    if (id.revision_min && *id.revision_max < *id.revision_min) {
      v->fail(v->text(), "revision_max >= revision_min (" + std::to_string(*id.revision_min) + ")");
    }
  }
  if (!id.any()) {
    node.fail("an empty identity",
              "at least one of vendor_id, product_code, revision_min, "
              "revision_max (or no identity key)");
  }
  return id;
}

// Methods the master knows how to run (CiA 402: 1-14 index pulse, 17-30 switches, 33/34 index
// only, 35/37 current position).
bool known_homing_method(std::int64_t m) {
  return (m >= 1 && m <= 14) || (m >= 17 && m <= 30) || m == 33 || m == 34 || m == 35 || m == 37;
}

CanHoming read_homing(const YamlNode& node) {
  CanHoming h;
  if (!node.is_map()) {
    if (node.as_choice({"none"}) == "none") {
      return h;
    }
  }
  node.expect_keys({"method", "speed_switch", "speed_zero", "acceleration", "offset_counts",
                    "timeout_ms", "on_start_up"});
  h.kind = CanHomingKind::cia402;
  const YamlNode m = node["method"];
  const std::int64_t method = m.as_int(-128, 127);
  if (!known_homing_method(method)) {
    m.fail(m.text(),
           "a CiA 402 homing method: 1..14, 17..30, 33, 34, 35 or 37 (35/37: the "
           "current position is home)");
  }
  h.method = static_cast<int>(method);
  const bool moves = method != 35 && method != 37;
  auto speed = [&](const char* key, std::uint32_t& out) {
    if (auto v = node.get(key)) {
      out = static_cast<std::uint32_t>(v->as_int(moves ? 1 : 0, 0xFFFFFFFFLL));
    } else if (moves) {
      node[key];  // throws: a method that moves needs it
    }
  };
  speed("speed_switch", h.speed_switch);
  speed("speed_zero", h.speed_zero);
  speed("acceleration", h.acceleration);
  if (auto v = node.get("offset_counts")) {
    h.offset_counts = static_cast<std::int32_t>(v->as_int(kInt32Min, kInt32Max));
  }
  if (auto v = node.get("timeout_ms")) {
    h.timeout_ms = static_cast<int>(v->as_int(100, 600'000));
  }
  if (auto v = node.get("on_start_up")) {
    h.on_start_up = v->as_bool();
  }
  return h;
}

CanBrake read_brake(const YamlNode& node) {
  node.expect_keys({"mode", "release_ms", "engage_ms"});
  CanBrake b;
  const std::string mode = node["mode"].as_choice({"none", "drive", "master"});
  b.mode = mode == "drive"    ? CanBrakeMode::drive
           : mode == "master" ? CanBrakeMode::master
                              : CanBrakeMode::none;
  if (auto v = node.get("release_ms")) {
    b.release_ms = static_cast<int>(v->as_int(0, 10'000));
  }
  if (auto v = node.get("engage_ms")) {
    b.engage_ms = static_cast<int>(v->as_int(0, 10'000));
  }
  return b;
}

CanNodeConfig read_node(const YamlNode& node) {
  node.expect_keys({"joint", "node_id", "counts_per_motor_turn", "gear_ratio", "direction",
                    "zero_offset_counts", "identity", "homing", "brake", "sdo"});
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
  if (auto v = node.get("identity")) {
    n.identity = read_identity(*v);
  }
  if (auto v = node.get("homing")) {
    n.homing = read_homing(*v);
  }
  if (auto v = node.get("brake")) {
    n.brake = read_brake(*v);
  }
  if (auto v = node.get("sdo")) {
    n.sdo = read_sdo_list(*v);
  }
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
                                         "following_error_window_counts",
                                         "following_error_timeout_ms",
                                         "software_position_limits",
                                         "software_limit_margin_rad",
                                         "sto_input_mask",
                                         "hold_with_brake",
                                         "hold_after_s",
                                         "sdo",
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

  if (auto v = root.get("following_error_window_counts")) {
    c.following_error_window_counts = read_u32(*v);
  }
  if (auto v = root.get("following_error_timeout_ms")) {
    c.following_error_timeout_ms = static_cast<int>(v->as_int(0, 65535));
  }
  if (auto v = root.get("software_position_limits")) {
    c.software_position_limits = v->as_bool();
  }
  if (auto v = root.get("software_limit_margin_rad")) {
    c.software_limit_margin_rad = v->as_double(0.0, 1.0);
  }
  if (auto v = root.get("sto_input_mask")) {
    c.sto_input_mask = read_u32(*v);
  }
  if (auto v = root.get("hold_with_brake")) {
    c.hold_with_brake = v->as_bool();
  }
  if (auto v = root.get("hold_after_s")) {
    c.hold_after_s = v->as_double(0.1, 3600.0);
  }
  if (auto v = root.get("sdo")) {
    c.sdo = read_sdo_list(*v);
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
  // A master-managed brake is worked from the cycle, so its output must travel in an RPDO.
  bool brake_output_mapped = false;
  for (const CanPdoConfig& p : c.rpdo) {
    for (const CanPdoEntry& e : p.entries) {
      brake_output_mapped = brake_output_mapped || (e.index == 0x60FE && e.sub == 1);
    }
  }
  for (std::size_t i = 0; i < items.size(); ++i) {
    const CanNodeConfig& n =
        c.nodes[static_cast<std::size_t>(items[i]["joint"].as_int(1, kCanJoints) - 1)];
    if (n.brake.mode == CanBrakeMode::master && !brake_output_mapped) {
      items[i]["brake"]["mode"].fail(
          "master",
          "drive or none, or map 0x60FE sub 1 (32 bits, physical outputs) in an RPDO: "
          "the master sets the brake output from the cycle");
    }
  }
  if (c.hold_with_brake) {
    // The standstill time is the whole point of holding: it must be given, not defaulted.
    if (!root.get("hold_after_s")) {
      root["hold_with_brake"].fail(
          "true without hold_after_s",
          "hold_after_s: the standstill [s, 0.1..3600] after which the brakes engage");
    }
    bool any_brake = false;
    for (const CanNodeConfig& n : c.nodes) {
      any_brake = any_brake || n.brake.mode != CanBrakeMode::none;
    }
    if (!any_brake) {
      root["hold_with_brake"].fail("true with no joint that has a brake",
                                   "false, or a `brake:` (drive or master) on the joints");
    }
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

std::uint8_t sdo_size(CanSdoType t) noexcept {
  switch (t) {
    case CanSdoType::u8:
    case CanSdoType::i8:
      return 1;
    case CanSdoType::u16:
    case CanSdoType::i16:
      return 2;
    case CanSdoType::u32:
    case CanSdoType::i32:
      return 4;
  }
  return 4;
}

const char* to_string(CanSdoType t) noexcept {
  for (const SdoTypeInfo& k : kSdoTypes) {
    if (k.type == t) {
      return k.name.data();
    }
  }
  return "?";
}

std::uint32_t CanSdoWrite::raw() const noexcept {
  const std::uint8_t size = sdo_size(type);
  const auto v = static_cast<std::uint32_t>(static_cast<std::uint64_t>(value) & 0xFFFFFFFFu);
  return size == 4 ? v : v & ((1u << (8 * size)) - 1u);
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
