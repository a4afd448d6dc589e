// kr210-drives: emulated CiA 402 drives (DriveEmulator, one per node) on one SocketCAN interface.
//
//   kr210-drives --interface vcan0 [--nodes 1-6] [--config config/can.yaml] [--drop P]
//                [--delay-cycles N] [--fault NODE@T] [--silence NODE@T] [--corrupt P]
//                [--refuse-enable NODE] [--fault-after-enable NODE@T] [--log FILE]
//                [--duration S] [--seed N] [--fifo PRIO] [--fault-code CODE]
//                [--device-name [NODE=]TEXT] [--vendor-id [NODE=]N] [--product-code [NODE=]N]
//                [--revision [NODE=]N] [--supported-modes [NODE=]MASK]
//
// Identity: every node answers 0x1018 (vendor id, product code, revision, serial 0x20260000 +
// node), 0x1008 device name (up to 128 bytes: segmented SDO), 0x1009 / 0x100A versions
// (--hardware-version / --software-version; empty: the object is absent, reads abort 0x06020000)
// and 0x6502 supported modes; the options set them for one node (NODE=) or for all. Numbers may be
// hex (0x...). --fault-code sets the EMCY / 0x603F code of --fault and --fault-after-enable
// (default 0x2310 continuous over-current).
//
// Every frame on the bus goes to every emulated node; what the nodes send goes out on the same
// socket. T is seconds since start. --log writes every frame received and sent in candump -L
// format ("(sec.usec) vcan0 123#DEADBEEF", FD as "123##<flags>DATA"). Exits cleanly on SIGINT
// and SIGTERM with a per-node summary on stderr (its CiA 402 state, NMT state, watchdog trips).
// Each drive watches the master's heartbeat as the master configured it (0x1016, 0x6007, 0x605A):
// a master that dies leaves the drives stopped by that watchdog, as real drives are.
// Exit status: 0 ok, 1 bus error, 2 bad arguments.
#include "kr210/can_backend/drive_emulator.hpp"
#include "kr210/can_backend/socketcan.hpp"
#include "kr210/config/can.hpp"

#include <CLI/CLI.hpp>

#include <sched.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <set>
#include <string>
#include <vector>

namespace {

namespace cb = kr210::can_backend;
using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

struct NodeAtTime {
  int node = 0;
  double t_s = 0.0;
};

NodeAtTime parse_node_at(const std::string& text, const char* option) {
  const auto at = text.find('@');
  try {
    if (at == std::string::npos) {
      throw std::invalid_argument("no @");
    }
    std::size_t used = 0;
    NodeAtTime out;
    out.node = std::stoi(text.substr(0, at), &used);
    if (used != at) {
      throw std::invalid_argument("node");
    }
    const std::string t = text.substr(at + 1);
    out.t_s = std::stod(t, &used);
    if (used != t.size() || out.t_s < 0.0) {
      throw std::invalid_argument("time");
    }
    return out;
  } catch (const std::exception&) {
    throw CLI::ValidationError(option, "'" + text + "' is not NODE@SECONDS, e.g. 3@2.5");
  }
}

std::set<int> parse_nodes(const std::string& text) {
  std::set<int> nodes;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto comma = text.find(',', pos);
    const std::string part =
        text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    const auto dash = part.find('-');
    try {
      const int first = std::stoi(part.substr(0, dash));
      const int last = dash == std::string::npos ? first : std::stoi(part.substr(dash + 1));
      if (first < 1 || last > 127 || first > last) {
        throw std::invalid_argument("range");
      }
      for (int n = first; n <= last; ++n) {
        nodes.insert(n);
      }
    } catch (const std::exception&) {
      throw CLI::ValidationError("--nodes", "'" + text + "' is not a node list like 1-6 or 1,3,5");
    }
    if (comma == std::string::npos) {
      break;
    }
    pos = comma + 1;
  }
  return nodes;
}

// "NODE=VALUE" with VALUE decimal or 0x hex (may be negative).
std::pair<int, long long> parse_node_value(const std::string& text, const char* option) {
  const auto eq = text.find('=');
  try {
    if (eq == std::string::npos) {
      throw std::invalid_argument(text);
    }
    std::size_t used = 0;
    const int node = std::stoi(text.substr(0, eq), &used);
    if (used != eq) {
      throw std::invalid_argument(text);
    }
    const std::string v = text.substr(eq + 1);
    const long long value = std::stoll(v, &used, 0);
    if (used != v.size()) {
      throw std::invalid_argument(text);
    }
    return {node, value};
  } catch (const std::logic_error&) {
    throw CLI::ValidationError(option, "'" + text + "' is not NODE=VALUE (e.g. 3=0x1234)");
  }
}

// candump -L: "(1700000000.123456) vcan0 123#DEADBEEF"; FD "123##1DEADBEEF"; RTR "123#R".
void log_frame(std::FILE* log, std::chrono::nanoseconds wall, const std::string& iface,
               const cb::Frame& f) {
  if (log == nullptr) {
    return;
  }
  const long long ns = wall.count();
  std::fprintf(log, "(%lld.%06lld) %s ", ns / 1'000'000'000LL, (ns % 1'000'000'000LL) / 1000,
               iface.c_str());
  if (cb::is_extended(f)) {
    std::fprintf(log, "%08X", f.id & cb::kExtIdMask);
  } else {
    std::fprintf(log, "%03X", f.id & cb::kStdIdMask);
  }
  if (cb::is_fd(f)) {
    const unsigned flags =
        ((f.flags & cb::kFlagBrs) ? 1u : 0u) | ((f.flags & cb::kFlagEsi) ? 2u : 0u);
    std::fprintf(log, "##%X", flags);
  } else if (cb::is_rtr(f)) {
    std::fprintf(log, "#R\n");
    return;
  } else {
    std::fputc('#', log);
  }
  for (std::size_t i = 0; i < f.len && i < cb::kFdMaxLen; ++i) {
    std::fprintf(log, "%02X", f.data[i]);
  }
  std::fputc('\n', log);
}

std::chrono::nanoseconds wall_now() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now().time_since_epoch());
}

// "[NODE=]VALUE": the node (0 = every node) and the value text.
std::pair<int, std::string> split_node_value(const std::string& text, const char* option) {
  const auto eq = text.find('=');
  if (eq == std::string::npos) {
    return {0, text};
  }
  try {
    std::size_t used = 0;
    const int node = std::stoi(text.substr(0, eq), &used);
    if (used != eq || node < 1 || node > 127) {
      throw std::invalid_argument("node");
    }
    return {node, text.substr(eq + 1)};
  } catch (const std::exception&) {
    throw CLI::ValidationError(option, "'" + text + "' is not [NODE=]VALUE with NODE 1..127");
  }
}

std::uint32_t parse_u32(const std::string& text, const char* option) {
  try {
    std::size_t used = 0;
    const unsigned long long v = std::stoull(text, &used, 0);
    if (used != text.size() || v > 0xFFFFFFFFull) {
      throw std::invalid_argument("range");
    }
    return static_cast<std::uint32_t>(v);
  } catch (const std::exception&) {
    throw CLI::ValidationError(option, "'" + text + "' is not a number 0..0xFFFFFFFF");
  }
}

struct Options {
  std::string interface;
  std::vector<std::string> device_names;
  std::vector<std::string> hardware_versions;
  std::vector<std::string> software_versions;
  std::vector<std::string> vendor_ids;
  std::vector<std::string> product_codes;
  std::vector<std::string> revisions;
  std::vector<std::string> supported_modes;
  std::string fault_code;
  std::string nodes = "1-6";
  std::string config = kr210::config::default_can_config_path();
  double drop = 0.0;
  double corrupt = 0.0;
  std::uint32_t delay_cycles = 0;
  std::vector<std::string> faults;
  std::vector<std::string> silences;
  std::vector<int> refuse_enable;
  std::vector<std::string> faults_after_enable;
  std::vector<int> sto;                // --sto NODE
  std::vector<std::string> positions;  // --position NODE=COUNTS (at power-on)
  std::string log;
  double duration_s = 0.0;
  std::uint64_t seed = 1;
  int fifo_priority = 0;
};

int run(const Options& opt) {
  const kr210::config::CanConfig cfg = kr210::config::load_can_config(opt.config);
  const std::string iface = opt.interface.empty() ? cfg.interface : opt.interface;
  const std::set<int> wanted = parse_nodes(opt.nodes);

  std::vector<NodeAtTime> faults;
  for (const auto& s : opt.faults) {
    faults.push_back(parse_node_at(s, "--fault"));
  }
  std::vector<NodeAtTime> silences;
  for (const auto& s : opt.silences) {
    silences.push_back(parse_node_at(s, "--silence"));
  }
  std::vector<NodeAtTime> faults_after_enable;
  for (const auto& s : opt.faults_after_enable) {
    faults_after_enable.push_back(parse_node_at(s, "--fault-after-enable"));
  }

  std::vector<std::unique_ptr<cb::DriveEmulator>> drives;
  std::set<int> known;
  for (int joint = 1; joint <= kr210::config::kCanJoints; ++joint) {
    const int id = cfg.nodes[static_cast<std::size_t>(joint - 1)].node_id;
    known.insert(id);
    if (wanted.count(id) == 0) {
      continue;
    }
    cb::DriveEmulatorConfig dc = cb::emulator_config(cfg, joint);
    dc.faults.drop_probability = opt.drop;
    dc.faults.corrupt_probability = opt.corrupt;
    dc.faults.delay_cycles = opt.delay_cycles;
    dc.faults.seed = opt.seed * 1000 + static_cast<std::uint64_t>(id);
    for (const auto& f : faults) {
      if (f.node == id) {
        dc.faults.fault_at =
            std::chrono::duration_cast<cb::Duration>(std::chrono::duration<double>(f.t_s));
      }
    }
    for (const auto& s : silences) {
      if (s.node == id) {
        dc.faults.silence_at =
            std::chrono::duration_cast<cb::Duration>(std::chrono::duration<double>(s.t_s));
      }
    }
    for (const auto& f : faults_after_enable) {
      if (f.node == id) {
        dc.faults.fault_after_enabled =
            std::chrono::duration_cast<cb::Duration>(std::chrono::duration<double>(f.t_s));
      }
    }
    for (int n : opt.refuse_enable) {
      dc.faults.refuse_enable = dc.faults.refuse_enable || n == id;
    }
    for (int n : opt.sto) {
      dc.commissioning.sto = dc.commissioning.sto || n == id;
    }
    for (const auto& s : opt.positions) {
      if (const auto [node, value] = parse_node_value(s, "--position"); node == id) {
        dc.axis.initial_position_counts = static_cast<std::int32_t>(value);
      }
    }
    if (!opt.fault_code.empty()) {
      const std::uint32_t code = parse_u32(opt.fault_code, "--fault-code");
      if (code > 0xFFFF || code == 0) {
        throw CLI::ValidationError("--fault-code",
                                   "'" + opt.fault_code + "' is not 0x0001..0xFFFF");
      }
      dc.faults.fault_error_code = static_cast<std::uint16_t>(code);
    }
    // Later options win, so "--device-name X --device-name 3=Y" names node 3 Y and the rest X.
    for (const auto& text : opt.device_names) {
      const auto [node, value] = split_node_value(text, "--device-name");
      if (node == 0 || node == id) {
        if (value.size() > cb::od::kMaxStringBytes) {
          throw CLI::ValidationError("--device-name", "a device name has at most " +
                                                          std::to_string(cb::od::kMaxStringBytes) +
                                                          " bytes, '" + value + "' has " +
                                                          std::to_string(value.size()));
        }
        dc.identity.device_name = value;
      }
    }
    auto strings = [id](const std::vector<std::string>& list, const char* option,
                        std::string& field) {
      for (const auto& text : list) {
        const auto [node, value] = split_node_value(text, option);
        if (value.size() > cb::od::kMaxStringBytes) {
          throw CLI::ValidationError(option, "at most " + std::to_string(cb::od::kMaxStringBytes) +
                                                 " bytes, '" + value + "' has " +
                                                 std::to_string(value.size()));
        }
        if (node == 0 || node == id) {
          field = value;
        }
      }
    };
    strings(opt.hardware_versions, "--hardware-version", dc.identity.hardware_version);
    strings(opt.software_versions, "--software-version", dc.identity.software_version);
    auto numbers = [id](const std::vector<std::string>& list, const char* option,
                        std::uint32_t& field) {
      for (const auto& text : list) {
        const auto [node, value] = split_node_value(text, option);
        if (node == 0 || node == id) {
          field = parse_u32(value, option);
        }
      }
    };
    numbers(opt.vendor_ids, "--vendor-id", dc.identity.vendor_id);
    numbers(opt.product_codes, "--product-code", dc.identity.product_code);
    numbers(opt.revisions, "--revision", dc.identity.revision);
    numbers(opt.supported_modes, "--supported-modes", dc.identity.supported_modes);
    drives.push_back(std::make_unique<cb::DriveEmulator>(dc));
  }
  for (int n : wanted) {
    if (known.count(n) == 0) {
      throw CLI::ValidationError("--nodes",
                                 "node " + std::to_string(n) + " is not in " + opt.config);
    }
  }
  auto check_node = [&known, &opt](int n, const char* option) {
    if (known.count(n) == 0) {
      throw CLI::ValidationError(option, "node " + std::to_string(n) + " is not in " + opt.config);
    }
  };
  for (const auto& f : faults)
    check_node(f.node, "--fault");
  for (const auto& s : silences)
    check_node(s.node, "--silence");
  for (const auto& f : faults_after_enable)
    check_node(f.node, "--fault-after-enable");
  for (int n : opt.refuse_enable)
    check_node(n, "--refuse-enable");
  for (int n : opt.sto)
    check_node(n, "--sto");
  for (const auto& s : opt.positions) {
    check_node(parse_node_value(s, "--position").first, "--position");
  }

  cb::SocketCanOptions so;
  so.interface = iface;
  so.fd = true;
  so.require_fd = cfg.fd;
  auto opened = cb::SocketCan::open(so);
  if (!opened) {
    std::fprintf(stderr, "kr210-drives: %s\n", opened.error.c_str());
    return 1;
  }
  cb::SocketCan bus = std::move(*opened.socket);

  std::FILE* log = nullptr;
  if (!opt.log.empty()) {
    log = std::fopen(opt.log.c_str(), "w");
    if (log == nullptr) {
      std::fprintf(stderr, "kr210-drives: cannot write the log %s\n", opt.log.c_str());
      return 2;
    }
  }

  if (opt.fifo_priority > 0) {
    // Beside a SCHED_FIFO master on few CPUs the drives must not be starved, as real drives
    // never are.
    sched_param sp{};
    sp.sched_priority = opt.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "kr210-drives: SCHED_FIFO %d refused (%s); running SCHED_OTHER\n",
                   opt.fifo_priority, std::strerror(errno));
    }
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::fprintf(stderr, "kr210-drives: %zu node(s) on %s%s\n", drives.size(), iface.c_str(),
               bus.fd_enabled() ? " (CAN FD enabled)" : "");

  const auto start = Clock::now();
  std::array<cb::Frame, 32> out;
  int exit_status = 0;
  std::uint64_t tx_failures = 0;
  while (g_stop == 0) {
    const auto now = std::chrono::duration_cast<cb::Duration>(Clock::now() - start);
    if (opt.duration_s > 0.0 && now >= std::chrono::duration<double>(opt.duration_s)) {
      break;
    }
    (void)bus.wait_readable(std::chrono::milliseconds(1));
    cb::Frame rx;
    std::chrono::nanoseconds stamp{0};
    for (;;) {
      const cb::RxResult r = bus.receive(rx, stamp);
      if (r == cb::RxResult::none) {
        break;
      }
      if (r == cb::RxResult::failed) {
        std::fprintf(stderr, "kr210-drives: receive failed (errno %d)\n", bus.last_errno());
        exit_status = 1;
        g_stop = 1;
        break;
      }
      if (r == cb::RxResult::error_frame) {
        continue;
      }
      log_frame(log, stamp.count() > 0 ? stamp : wall_now(), iface, rx);
      const auto t = std::chrono::duration_cast<cb::Duration>(Clock::now() - start);
      for (auto& d : drives) {
        d->on_frame(rx, t);
      }
    }
    const auto t = std::chrono::duration_cast<cb::Duration>(Clock::now() - start);
    for (auto& d : drives) {
      for (std::size_t n = d->poll(t, out); n > 0; n = d->poll(t, out)) {
        for (std::size_t i = 0; i < n; ++i) {
          if (bus.send(out[i]) == cb::TxResult::ok) {
            log_frame(log, wall_now(), iface, out[i]);
          } else {
            ++tx_failures;
          }
        }
      }
    }
  }
  if (log != nullptr) {
    std::fclose(log);
  }
  for (const auto& d : drives) {
    const auto& c = d->counters();
    std::fprintf(
        stderr,
        "node %d: %s, nmt 0x%02X, position %d, rx %llu, tx %llu, dropped %llu, corrupted "
        "%llu, sdo %llu (aborts %llu), syncs %llu, watchdog trips %llu, brake %s, setpoints "
        "against the brake %llu\n",
        d->node(), cb::cia402::to_string(d->state()), static_cast<unsigned>(d->nmt_state()),
        d->position_counts(), static_cast<unsigned long long>(c.received),
        static_cast<unsigned long long>(c.sent), static_cast<unsigned long long>(c.dropped),
        static_cast<unsigned long long>(c.corrupted),
        static_cast<unsigned long long>(c.sdo_requests),
        static_cast<unsigned long long>(c.sdo_aborts), static_cast<unsigned long long>(c.syncs),
        static_cast<unsigned long long>(c.watchdog_trips), d->brake_open() ? "open" : "closed",
        static_cast<unsigned long long>(c.setpoints_against_brake));
  }
  if (tx_failures > 0) {
    std::fprintf(stderr, "kr210-drives: %llu frame(s) could not be sent\n",
                 static_cast<unsigned long long>(tx_failures));
  }
  return exit_status;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kr210-drives: emulated CiA 402 drives on a SocketCAN interface"};
  Options opt;
  app.add_option("--interface", opt.interface, "CAN interface (default: interface of the config)");
  app.add_option("--nodes", opt.nodes, "node ids to emulate, e.g. 1-6 or 1,3,5")
      ->capture_default_str();
  app.add_option("--config", opt.config, "drive bus configuration")->capture_default_str();
  app.add_option("--drop", opt.drop, "fraction of sent frames to drop")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--corrupt", opt.corrupt, "fraction of sent frames to corrupt")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--delay-cycles", opt.delay_cycles,
                 "send TPDOs this many SYNCs late (SDO responses as many interpolation periods)");
  app.add_option("--fault", opt.faults, "NODE@T: node enters fault T seconds after start");
  app.add_option("--silence", opt.silences, "NODE@T: node's heartbeat stops at T seconds");
  app.add_option("--refuse-enable", opt.refuse_enable,
                 "NODE: stays in switch on disabled whatever it is told");
  app.add_option("--fault-after-enable", opt.faults_after_enable,
                 "NODE@T: node enters fault T seconds after it first reached Operation enabled");
  app.add_option("--sto", opt.sto,
                 "NODE: Safe Torque Off input active (switches on, never enables; 0x60FD bit 3)");
  app.add_option("--position", opt.positions,
                 "NODE=COUNTS: position actual at power-on (an absolute encoder's reading)");
  app.add_option("--log", opt.log, "candump -L log of every frame received and sent");
  app.add_option("--duration", opt.duration_s, "stop after S seconds (default: until a signal)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", opt.seed, "seed of the drop and corrupt randomness")
      ->capture_default_str();
  app.add_option("--fifo", opt.fifo_priority,
                 "run SCHED_FIFO at this priority (1..99; 0 = SCHED_OTHER)")
      ->check(CLI::Range(0, 99));
  app.add_option("--fault-code", opt.fault_code,
                 "EMCY / 0x603F code of --fault and --fault-after-enable (default 0x2310)");
  app.add_option("--device-name", opt.device_names,
                 "[NODE=]TEXT: 0x1008 device name (up to 128 bytes)");
  app.add_option("--hardware-version", opt.hardware_versions,
                 "[NODE=]TEXT: 0x1009 (empty: the object does not exist)");
  app.add_option("--software-version", opt.software_versions,
                 "[NODE=]TEXT: 0x100A (empty: the object does not exist)");
  app.add_option("--vendor-id", opt.vendor_ids, "[NODE=]N: 0x1018 sub 1");
  app.add_option("--product-code", opt.product_codes, "[NODE=]N: 0x1018 sub 2");
  app.add_option("--revision", opt.revisions, "[NODE=]N: 0x1018 sub 3");
  app.add_option("--supported-modes", opt.supported_modes,
                 "[NODE=]MASK: 0x6502 (bit 7 CSP, 5 homing, 0 pp, ...)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    return run(opt);
  } catch (const CLI::ValidationError& e) {
    std::fprintf(stderr, "kr210-drives: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kr210-drives: error: %s\n", e.what());
    return 2;
  }
}
