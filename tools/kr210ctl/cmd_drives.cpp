// kr210ctl drives SUBCOMMAND: commissioning of the CiA 402 drives (see drives.hpp).
//
//   kr210ctl drives scan   [--json]   which node ids 1..127 answer, with their identity
//   kr210ctl drives status [--json]   per configured node: NMT, CiA 402 state, errors
//
// Subcommands of other files (cmd_drives_actions.cpp) register through DrivesRegistrar.
#include "cli_util.hpp"
#include "drives.hpp"
#include "drives_bus.hpp"
#include "kr210/can_backend/cia402.hpp"
#include "kr210/can_backend/error_names.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace kr210::cli {

std::vector<DrivesSubcommand>& drives_registry() {
  static std::vector<DrivesSubcommand> subcommands;
  return subcommands;
}

void add_drives_options(CLI::App& app, DrivesOptions& options) {
  app.add_option("--can-config", options.can_config,
                 "drive bus file (default: $KR210_CAN_CONFIG, else config/can.yaml)");
  app.add_option("--interface", options.interface,
                 "CAN interface (default: the interface of the bus file)");
  app.add_flag("--json", options.json, "JSON on stdout (logs stay on stderr)");
  app.add_option("--timeout-ms", options.timeout_ms,
                 "SDO response timeout per request [ms] (default: the bus file's sdo_timeout_ms)")
      ->check(integer_in(1, 10000, "ms"));
  app.add_option("--listen-ms", options.listen_ms,
                 "take in heartbeats, boot-ups and EMCYs this long first [ms] (default: twice the "
                 "heartbeat period + 50, at least 200)")
      ->check(integer_in(1, 600000, "ms"));
}

config::CanConfig load_drives_config(const DrivesOptions& options) {
  std::string path = options.can_config;
  if (path.empty()) {
    const char* env = std::getenv("KR210_CAN_CONFIG");
    path = env != nullptr && *env != '\0' ? env : config::default_can_config_path();
  }
  config::CanConfig cfg = config::load_can_config(path);
  if (!options.interface.empty()) {
    cfg.interface = options.interface;
  }
  if (options.timeout_ms > 0) {
    cfg.sdo_timeout_ms = options.timeout_ms;
  }
  return cfg;
}

namespace {

namespace cb = can_backend;
namespace co = can_backend::canopen;

std::string hex_text(std::uint32_t value, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, static_cast<unsigned>(value));
  return buf;
}

const char* nmt_name(std::optional<co::NmtState> s) {
  if (!s) {
    return "unknown";
  }
  switch (*s) {
    case co::NmtState::boot_up:
      return "boot-up";
    case co::NmtState::stopped:
      return "stopped";
    case co::NmtState::operational:
      return "operational";
    case co::NmtState::pre_operational:
      return "pre-operational";
  }
  return "unknown";
}

/// The joint (1..6) of a node id in the bus file, 0 when not configured.
int joint_of(const config::CanConfig& cfg, int node) {
  for (const config::CanNodeConfig& n : cfg.nodes) {
    if (n.node_id == node) {
      return n.joint;
    }
  }
  return 0;
}

Json emcy_json(std::uint16_t code) {
  return Json{{"code", code}, {"hex", hex_text(code, 4)}, {"name", cb::names::emcy_name(code)}};
}

Json abort_json(const cb::SdoError& e) {
  Json out{{"object", cb::object_text(e.index, e.sub)}};
  if (e.timed_out()) {
    out["abort_code"] = nullptr;
    out["error"] = "no answer";
  } else {
    out["abort_code"] = e.abort_code;
    out["abort_hex"] = hex_text(e.abort_code, 8);
    out["abort"] = cb::names::sdo_abort_name(e.abort_code);
  }
  out["message"] = e.what();
  return out;
}

// Reads of one node that may fail one by one: each failure is kept (by name) and the rest go on.
struct NodeReader {
  DrivesBus& bus;
  co::NodeId node;
  Json errors = Json::array();
  bool answered = false;  // at least one read came back (a value or an abort)

  template <typename Read>
  auto get(Read read) -> std::optional<decltype(read())> {
    try {
      auto v = read();
      answered = true;
      return v;
    } catch (const cb::SdoError& e) {
      answered = answered || !e.timed_out();
      spdlog::warn("drives: {}", e.what());
      errors.push_back(abort_json(e));
      return std::nullopt;
    }
  }
  std::optional<std::uint32_t> u32(std::uint16_t index, std::uint8_t sub) {
    return get([&] { return bus.sdo().read_u32(node, index, sub); });
  }
  std::optional<std::string> text(std::uint16_t index, std::uint8_t sub) {
    return get([&] { return bus.sdo().read_string(node, index, sub); });
  }
};

Json optional_json(const std::optional<std::uint32_t>& v) {
  return v ? Json(*v) : Json(nullptr);
}
Json optional_json(const std::optional<std::string>& v) {
  return v ? Json(*v) : Json(nullptr);
}

std::string device_type_text(std::uint32_t type) {
  const std::uint32_t profile = type & 0xFFFFu;
  std::string text = hex_text(type, 8) + " (CiA " + std::to_string(profile);
  if (profile == 402) {
    const std::uint32_t kind = type >> 16 & 0xFFu;
    text += kind == 0x01   ? " frequency converter"
            : kind == 0x02 ? " servo drive"
            : kind == 0x03 ? " stepper motor"
                           : " drive";
  }
  return text + ")";
}

std::chrono::milliseconds listen_time(const config::CanConfig& cfg, const DrivesOptions& options) {
  if (options.listen_ms > 0) {
    return std::chrono::milliseconds(options.listen_ms);
  }
  // Long enough for every producer of the bus file's period to send twice.
  return std::chrono::milliseconds(std::max(200, 2 * cfg.heartbeat_producer_ms + 50));
}

int run_drives_scan(const DrivesOptions& options) {
  const config::CanConfig cfg = load_drives_config(options);
  DrivesBus bus(cfg);
  const auto listen = listen_time(cfg, options);
  spdlog::info("drives scan: listening {} ms on {}, then an SDO read of 0x1000 to nodes 1-127",
               listen.count(), bus.interface());
  bus.listen_until(DrivesBus::Clock::now() + listen);
  std::vector<int> all;
  for (int n = 1; n <= co::kMaxNodeId; ++n) {
    all.push_back(n);
  }
  for (int attempt = 0; attempt < std::max(1, cfg.sdo_attempts); ++attempt) {
    std::vector<int> silent;
    for (int n : all) {
      if (!bus.seen(n).sdo_answer) {
        silent.push_back(n);
      }
    }
    bus.probe(silent, std::chrono::milliseconds(std::max(20, cfg.sdo_timeout_ms)));
  }

  Json nodes = Json::array();
  std::vector<int> found;
  std::string text;
  for (int n = 1; n <= co::kMaxNodeId; ++n) {
    const DrivesBus::Seen& seen = bus.seen(n);
    if (!seen.sdo_answer && !seen.heartbeat && !seen.boot_up) {
      continue;
    }
    found.push_back(n);
    NodeReader r{bus, static_cast<co::NodeId>(n)};
    const auto type = r.u32(0x1000, 0);
    const auto name = r.text(0x1008, 0);
    const auto hw = r.text(0x1009, 0);
    const auto sw = r.text(0x100A, 0);
    const auto vendor = r.u32(0x1018, 1);
    const auto product = r.u32(0x1018, 2);
    const auto revision = r.u32(0x1018, 3);
    const auto serial = r.u32(0x1018, 4);
    Json seen_by = Json::array();
    if (seen.boot_up) {
      seen_by.push_back("boot-up");
    }
    if (seen.heartbeat) {
      seen_by.push_back("heartbeat");
    }
    if (seen.sdo_answer || r.answered) {
      seen_by.push_back("sdo");
    }
    const int joint = joint_of(cfg, n);
    Json node{{"node", n},
              {"joint", joint > 0 ? Json(joint) : Json(nullptr)},
              {"seen_by", seen_by},
              {"nmt_state", nmt_name(seen.nmt)},
              {"device_type", optional_json(type)},
              {"device_name", optional_json(name)},
              {"hardware_version", optional_json(hw)},
              {"software_version", optional_json(sw)},
              {"identity",
               {{"vendor_id", optional_json(vendor)},
                {"product_code", optional_json(product)},
                {"revision", optional_json(revision)},
                {"serial", optional_json(serial)}}},
              {"errors", r.errors}};
    nodes.push_back(node);
    auto or_dash = [](const std::optional<std::uint32_t>& v) {
      return v ? hex_text(*v, 8) : std::string("-");
    };
    text += "node " + std::to_string(n) +
            (joint > 0 ? " (joint A" + std::to_string(joint) + ")" : " (not in the bus file)") +
            ": NMT " + nmt_name(seen.nmt) + "\n";
    text += "  device type " + (type ? device_type_text(*type) : std::string("-")) + "\n";
    text += "  name        " + name.value_or("-") + "\n";
    text += "  hardware    " + hw.value_or("-") + ", software " + sw.value_or("-") + "\n";
    text += "  identity    vendor " + or_dash(vendor) + ", product " + or_dash(product) +
            ", revision " + or_dash(revision) + ", serial " + or_dash(serial) + "\n";
    for (const Json& e : r.errors) {
      text += "  " + e["object"].get<std::string>() + ": " +
              (e["abort_code"].is_null() ? std::string("no answer")
                                         : e["abort_hex"].get<std::string>() + " (" +
                                               e["abort"].get<std::string>() + ")") +
              "\n";
    }
  }
  std::vector<int> missing;
  for (const config::CanNodeConfig& c : cfg.nodes) {
    if (std::find(found.begin(), found.end(), c.node_id) == found.end()) {
      missing.push_back(c.node_id);
    }
  }
  const int status = missing.empty() ? kExitOk : kExitFailure;
  if (options.json) {
    print_json(Json{{"interface", bus.interface()},
                    {"nodes", nodes},
                    {"found", found},
                    {"configured_missing", missing},
                    {"exit_status", status}});
  } else {
    std::fputs(text.c_str(), stdout);
    std::string ids;
    for (int n : found) {
      ids += " " + std::to_string(n);
    }
    std::printf("scan: %zu node(s) answer on %s:%s\n", found.size(), bus.interface().c_str(),
                ids.c_str());
    for (int n : missing) {
      std::printf("scan: node %d (joint A%d) of the bus file does not answer\n", n,
                  joint_of(cfg, n));
    }
  }
  return status;
}

const char* mode_name(std::int8_t mode) {
  switch (mode) {
    case 0:
      return "no mode";
    case 1:
      return "profile position";
    case 2:
      return "velocity";
    case 3:
      return "profile velocity";
    case 4:
      return "profile torque";
    case 6:
      return "homing";
    case 7:
      return "interpolated position";
    case 8:
      return "cyclic synchronous position";
    case 9:
      return "cyclic synchronous velocity";
    case 10:
      return "cyclic synchronous torque";
    default:
      return mode < 0 ? "manufacturer specific" : "reserved";
  }
}

/// Names of the statusword bits that are set (bits 12 and 13 by the mode shown in 0x6061).
std::vector<std::string> statusword_bits(std::uint16_t sw, std::int8_t mode) {
  static const char* const kNames[16] = {
      "ready_to_switch_on", "switched_on",      "operation_enabled",  "fault",
      "voltage_enabled",    "quick_stop",       "switch_on_disabled", "warning",
      "manufacturer_8",     "remote",           "target_reached",     "internal_limit_active",
      "mode_specific_12",   "mode_specific_13", "manufacturer_14",    "manufacturer_15"};
  std::vector<std::string> out;
  for (int bit = 0; bit < 16; ++bit) {
    if ((sw & (1u << bit)) == 0) {
      continue;
    }
    std::string name = kNames[bit];
    if (bit == 12) {
      name = mode == 6                 ? "homing_attained"
             : mode >= 8 && mode <= 10 ? "drive_follows_command"
                                       : name;
    } else if (bit == 13) {
      name = mode == 6 ? "homing_error" : mode == 8 ? "following_error" : name;
    }
    out.push_back(name);
  }
  return out;
}

std::vector<std::string> error_register_bits(std::uint8_t reg) {
  std::vector<std::string> out;
  for (int bit = 0; bit < 8; ++bit) {
    if ((reg & (1u << bit)) != 0) {
      out.emplace_back(cb::names::error_register_bit_name(bit));
    }
  }
  return out;
}

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) {
    out += (out.empty() ? "" : " ") + s;
  }
  return out.empty() ? "-" : out;
}

int run_drives_status(const DrivesOptions& options) {
  const config::CanConfig cfg = load_drives_config(options);
  DrivesBus bus(cfg);
  const auto listen = listen_time(cfg, options);
  spdlog::info("drives status: listening {} ms on {} for heartbeats and EMCYs", listen.count(),
               bus.interface());
  bus.listen_until(DrivesBus::Clock::now() + listen);

  Json nodes = Json::array();
  std::string text;
  std::vector<int> silent;
  for (const config::CanNodeConfig& c : cfg.nodes) {
    const auto id = static_cast<co::NodeId>(c.node_id);
    NodeReader r{bus, id};
    const auto sw = r.u32(cb::cia402::kObjStatusword, 0);
    const auto mode_raw = r.u32(cb::cia402::kObjModesDisplay, 0);
    const auto error_code = r.u32(cb::cia402::kObjErrorCode, 0);
    const auto error_register = r.u32(0x1001, 0);
    const auto history_count = r.u32(0x1003, 0);
    Json history = Json::array();
    std::string history_text;
    for (std::uint32_t i = 1; history_count && i <= *history_count && i <= 254; ++i) {
      const auto entry = r.u32(0x1003, static_cast<std::uint8_t>(i));
      if (!entry) {
        break;
      }
      Json e = emcy_json(static_cast<std::uint16_t>(*entry & 0xFFFFu));
      e["info"] = *entry >> 16;
      history.push_back(e);
      history_text += "\n    " + std::to_string(i) + ": " +
                      cb::names::describe_emcy(static_cast<std::uint16_t>(*entry & 0xFFFFu));
    }
    // A node that answers neither SDO nor heartbeat is not there: the command failed for it.
    const DrivesBus::Seen& seen = bus.seen(c.node_id);
    const bool present = r.answered || seen.heartbeat || seen.boot_up;
    if (!present) {
      silent.push_back(c.node_id);
    }
    const auto mode = static_cast<std::int8_t>(mode_raw.value_or(0));
    const std::string state =
        sw ? cb::cia402::to_string(cb::cia402::decode_statusword(static_cast<std::uint16_t>(*sw)))
           : "unknown";
    const std::vector<std::string> bits =
        sw ? statusword_bits(static_cast<std::uint16_t>(*sw), mode) : std::vector<std::string>{};
    const std::vector<std::string> reg_bits =
        error_register ? error_register_bits(static_cast<std::uint8_t>(*error_register))
                       : std::vector<std::string>{};
    Json last_emcy = nullptr;
    if (!seen.emcys.empty()) {
      const co::Emcy& e = seen.emcys.back();
      last_emcy = emcy_json(e.error_code);
      last_emcy["error_register"] = e.error_register;
    }
    nodes.push_back(
        Json{{"node", c.node_id},
             {"joint", c.joint},
             {"answers", present},
             {"nmt_state", nmt_name(seen.nmt)},
             {"cia402_state", state},
             {"statusword", optional_json(sw)},
             {"statusword_bits", bits},
             {"mode_display", mode_raw ? Json(mode) : Json(nullptr)},
             {"mode_display_name", mode_raw ? Json(mode_name(mode)) : Json(nullptr)},
             {"last_emcy", last_emcy},
             {"error_code",
              error_code ? emcy_json(static_cast<std::uint16_t>(*error_code)) : Json(nullptr)},
             {"error_register", optional_json(error_register)},
             {"error_register_bits", reg_bits},
             {"error_history", history},
             {"errors", r.errors}});
    text += "node " + std::to_string(c.node_id) + " (joint A" + std::to_string(c.joint) +
            "): " + (present ? "" : "NOT ANSWERING, ") + "NMT " + nmt_name(seen.nmt) +
            ", CiA 402 " + state + "\n";
    text +=
        "  statusword " + (sw ? hex_text(*sw, 4) : std::string("-")) + ": " + joined(bits) + "\n";
    text += "  mode       " +
            (mode_raw ? std::to_string(mode) + " (" + mode_name(mode) + ")" : std::string("-")) +
            "\n";
    text += "  last EMCY  " +
            (seen.emcys.empty() ? std::string("none seen")
                                : cb::names::describe_emcy(seen.emcys.back().error_code)) +
            "\n";
    text += "  error code " +
            (error_code ? cb::names::describe_emcy(static_cast<std::uint16_t>(*error_code))
                        : std::string("-")) +
            ", error register " +
            (error_register ? hex_text(*error_register, 2) + " " + joined(reg_bits)
                            : std::string("-")) +
            "\n";
    text += "  error history " +
            (history_count ? std::to_string(*history_count) : std::string("-")) + history_text +
            "\n";
    for (const Json& e : r.errors) {
      text += "  " + e["message"].get<std::string>() + "\n";
    }
  }
  const int status = silent.empty() ? kExitOk : kExitFailure;
  if (options.json) {
    print_json(Json{{"interface", bus.interface()},
                    {"nodes", nodes},
                    {"not_answering", silent},
                    {"exit_status", status}});
  } else {
    std::fputs(text.c_str(), stdout);
  }
  return status;
}

const DrivesRegistrar drives_scan_registrar{
    "scan", "list the node ids 1..127 that answer, with device type, name, versions and identity",
    [](CLI::App& /*app*/, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      return [opt] { return run_drives_scan(*opt); };
    }};

const DrivesRegistrar drives_status_registrar{
    "status",
    "per configured node: NMT state, CiA 402 state, mode, statusword bits, last EMCY, errors",
    [](CLI::App& /*app*/, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      return [opt] { return run_drives_status(*opt); };
    }};

const Registrar cmd_drives_registrar{
    "drives", "commission the CiA 402 drives: scan, status, and the actions of drives.hpp",
    [](CLI::App& app) -> Runner {
      app.require_subcommand(1);
      struct Chosen {
        CLI::App* app;
        std::shared_ptr<DrivesOptions> options;  // CLI11 writes into it while parsing
        Runner run;
      };
      auto chosen = std::make_shared<std::vector<Chosen>>();
      for (const DrivesSubcommand& s : drives_registry()) {
        CLI::App* sub = app.add_subcommand(s.name, s.description);
        auto options = std::make_shared<DrivesOptions>();
        add_drives_options(*sub, *options);
        chosen->push_back({sub, options, s.setup(*sub, options)});
      }
      return [chosen] {
        for (const Chosen& c : *chosen) {
          if (c.app->parsed()) {
            return c.run();
          }
        }
        return kExitUsage;
      };
    }};

}  // namespace
}  // namespace kr210::cli
