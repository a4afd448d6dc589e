// kr210ctl drives ACTION: the explicit commissioning actions (see drives.hpp), each a separate
// step that ends with every drive disabled:
//
//   kr210ctl drives enable      [--hold S] [--json]   configure, switch on, enable every drive,
//                                                     hold position S seconds, disable
//   kr210ctl drives disable     [--json]              disable voltage to every drive by SDO
//   kr210ctl drives reset-fault [--joint N] [--json]  fault reset of the drives in fault
//   kr210ctl drives home        [--joint N] [--method M] [--json]
//                                                     CiA 402 homing of the configured joints
//
// Bring-up stops at Switched on when a drive shows Safe Torque Off ("STO active on node N"),
// and enabling is refused then. Homing runs only on joints whose can.yaml entry configures it,
// or on one joint named with --joint and --method.
#include "drives.hpp"
#include "drives_text.hpp"

#include "kr210/can_backend/can_hardware.hpp"
#include "kr210/config/robot.hpp"
#include "numbers.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <thread>

namespace kr210::cli {
namespace {

using nlohmann::json;
namespace cb = kr210::can_backend;

struct DrivesActionOptions {
  int joint = 0;        // 1..6, 0 = every joint
  int method = 0;       // home --method (0: the configured one)
  double hold_s = 0.0;  // enable --hold
};

std::string drives_actions_hex(std::uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%0*X", digits, v);
  return buf;
}

/// The backend with the robot's joint limits (the drive-side 0x607D and the start-up check).
std::unique_ptr<cb::CanHardware> make_drives_hardware(const DrivesOptions& options) {
  config::CanConfig bus = load_drives_config(options);
  const config::RobotConfig robot = config::load_robot(config::default_robot_path());
  cb::CanHardwareOptions o;
  o.have_joint_limits = true;
  for (int j = 0; j < hal::kNumJoints; ++j) {
    o.joint_lower_rad[static_cast<std::size_t>(j)] = robot.model.limits.lower_rad[j];
    o.joint_upper_rad[static_cast<std::size_t>(j)] = robot.model.limits.upper_rad[j];
  }
  return std::make_unique<cb::CanHardware>(std::move(bus), o);
}

json action_node_json(const cb::CanHardware& hw, int joint) {
  const cb::CanNodeStats& s = hw.node_stats(joint);
  json n{{"joint", joint + 1},
         {"node", hw.config().nodes[static_cast<std::size_t>(joint)].node_id},
         {"state", cb::cia402::to_string(s.state)},
         {"statusword", drives_actions_hex(s.statusword, 4)},
         {"position_counts", s.position_counts},
         {"sto_active", s.sto_active}};
  if (s.identity_read) {
    n["identity"] = {{"vendor_id", drives_actions_hex(s.vendor_id, 8)},
                     {"product_code", drives_actions_hex(s.product_code, 8)},
                     {"revision", drives_actions_hex(s.revision, 8)}};
  }
  return n;
}

json action_nodes_json(const cb::CanHardware& hw) {
  json nodes = json::array();
  for (int j = 0; j < hal::kNumJoints; ++j) {
    nodes.push_back(action_node_json(hw, j));
  }
  return nodes;
}

/// Prints the result (JSON on stdout, or drives_action_text) and returns the exit status.
int finish_drives_action(const DrivesOptions& options, json out, const std::string& error) {
  out["ok"] = error.empty();
  if (!error.empty()) {
    out["error"] = error;
    out["exit_status"] = kExitFailure;  // as main's error JSON
    std::fprintf(stderr, "kr210ctl: error: %s\n", error.c_str());
  }
  if (options.json) {
    std::printf("%s\n", out.dump(-1, ' ', false, json::error_handler_t::replace).c_str());
  } else {
    std::fputs(drives_action_text(out).c_str(), stdout);
  }
  return error.empty() ? kExitOk : kExitFailure;
}

/// Each drive's CiA 402 state as the backend last saw it (after shutdown: the state it was left
/// in).
json drives_states_at_end(const cb::CanHardware& hw) {
  json states = json::array();
  for (int j = 0; j < hal::kNumJoints; ++j) {
    states.push_back(cb::cia402::to_string(hw.node_stats(j).state));
  }
  return states;
}

/// configure + switch on; the error text, empty on success.
std::string bring_up_to_switched_on(cb::CanHardware& hw) {
  if (hal::Status s = hw.configure(); !s.ok) {
    return s.message;
  }
  if (hal::Status s = hw.switch_on(); !s.ok) {
    return s.message;
  }
  return {};
}

/// Ends with every drive disabled; a failure to disable is added to `error`.
void drives_disable_at_end(cb::CanHardware& hw, std::string& error) {
  if (hal::Status s = hw.shutdown(); !s.ok) {
    error += (error.empty() ? "" : "; ") + s.message;
  }
}

int run_drives_enable(const DrivesOptions& options, const DrivesActionOptions& a) {
  auto hw = make_drives_hardware(options);
  json out{{"action", "enable"}};
  std::string error = bring_up_to_switched_on(*hw);
  bool enabled = false;
  if (error.empty()) {
    if (hal::Status s = hw->enable_operation(); !s.ok) {
      error = s.message;
    } else {
      enabled = true;
    }
  }
  out["nodes"] = action_nodes_json(*hw);
  out["enabled"] = enabled;
  if (enabled && a.hold_s > 0.0) {
    // Hold the measured position with the cycle running (setpoints, SYNC, heartbeat).
    const auto period = std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::duration<double>(1.0 / hw->config().rate_hz));
    const auto t0 = std::chrono::steady_clock::now();
    auto next = t0;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(a.hold_s)) {
      const auto t =
          std::chrono::duration_cast<hal::Duration>(std::chrono::steady_clock::now() - t0);
      if (hw->read(t, period) != hal::ReturnType::ok ||
          hw->write(t, period) != hal::ReturnType::ok) {
        error = std::string("while holding: ") + hw->error_message();
        break;
      }
      next += period;
      std::this_thread::sleep_until(next);
    }
    out["held_s"] = a.hold_s;
  }
  drives_disable_at_end(*hw, error);
  out["disabled"] = true;
  out["states_at_end"] = drives_states_at_end(*hw);
  return finish_drives_action(options, out, error);
}

int run_drives_disable(const DrivesOptions& options) {
  auto hw = make_drives_hardware(options);
  json out{{"action", "disable"}};
  json nodes = json::array();
  std::string error;
  for (int j = 0; j < hal::kNumJoints; ++j) {
    const int id = hw->config().nodes[static_cast<std::size_t>(j)].node_id;
    try {
      hw->write_object(j, cb::cia402::kObjControlword, 0, 2, cb::cia402::cw::kDisableVoltage);
      const auto sw = static_cast<std::uint16_t>(hw->read_object(j, cb::cia402::kObjStatusword, 0));
      nodes.push_back({{"joint", j + 1},
                       {"node", id},
                       {"state", cb::cia402::to_string(cb::cia402::decode_statusword(sw))},
                       {"statusword", drives_actions_hex(sw, 4)}});
    } catch (const std::exception& e) {
      error += (error.empty() ? "" : "; ") + std::string(e.what());
      nodes.push_back({{"joint", j + 1}, {"node", id}, {"state", "no answer"}});
    }
  }
  try {
    hw->nmt(cb::canopen::NmtCommand::enter_pre_operational, 0);
  } catch (const std::exception& e) {
    error += (error.empty() ? "" : "; ") + std::string(e.what());
  }
  out["nodes"] = nodes;
  return finish_drives_action(options, out, error);
}

int run_drives_reset_fault(const DrivesOptions& options, const DrivesActionOptions& a) {
  auto hw = make_drives_hardware(options);
  json out{{"action", "reset-fault"}};
  json nodes = json::array();
  std::string error;
  const auto timeout = std::chrono::milliseconds(hw->config().transition_timeout_ms);
  for (int j = 0; j < hal::kNumJoints; ++j) {
    if (a.joint != 0 && a.joint != j + 1) {
      continue;
    }
    const int id = hw->config().nodes[static_cast<std::size_t>(j)].node_id;
    json n{{"joint", j + 1}, {"node", id}};
    try {
      auto sw = static_cast<std::uint16_t>(hw->read_object(j, cb::cia402::kObjStatusword, 0));
      const cb::cia402::State before = cb::cia402::decode_statusword(sw);
      n["state_before"] = cb::cia402::to_string(before);
      const bool faulted =
          before == cb::cia402::State::fault || before == cb::cia402::State::fault_reaction_active;
      n["was_in_fault"] = faulted;
      if (faulted) {
        const std::uint32_t code = hw->read_object(j, cb::cia402::kObjErrorCode, 0) & 0xFFFFu;
        n["error_code"] = drives_actions_hex(code, 4);
        // The reset acts on the 0 -> 1 edge of bit 7; it ends in Switch on disabled.
        hw->write_object(j, cb::cia402::kObjControlword, 0, 2, cb::cia402::cw::kDisableVoltage,
                         false);
        hw->write_object(j, cb::cia402::kObjControlword, 0, 2, cb::cia402::cw::kFaultReset, false);
        const auto t0 = std::chrono::steady_clock::now();
        do {
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
          sw = static_cast<std::uint16_t>(hw->read_object(j, cb::cia402::kObjStatusword, 0));
        } while ((sw & cb::cia402::sw::kFault) != 0 &&
                 std::chrono::steady_clock::now() - t0 < timeout);
        hw->write_object(j, cb::cia402::kObjControlword, 0, 2, cb::cia402::cw::kDisableVoltage,
                         false);
        if ((sw & cb::cia402::sw::kFault) != 0) {
          error += (error.empty() ? "" : "; ") + std::string("node ") + std::to_string(id) +
                   " (joint A" + std::to_string(j + 1) +
                   ") stays in fault after a fault reset "
                   "(error code " +
                   drives_actions_hex(code, 4) + "): the cause is still there";
        }
      }
      n["state"] = cb::cia402::to_string(cb::cia402::decode_statusword(sw));
      n["statusword"] = drives_actions_hex(sw, 4);
    } catch (const std::exception& e) {
      error += (error.empty() ? "" : "; ") + std::string(e.what());
      n["state"] = "no answer";
    }
    nodes.push_back(n);
  }
  out["nodes"] = nodes;
  return finish_drives_action(options, out, error);
}

int run_drives_home(const DrivesOptions& options, const DrivesActionOptions& a) {
  auto hw = make_drives_hardware(options);
  const config::CanConfig& bus = hw->config();
  // Which joints, with which homing: never one nobody configured or asked for.
  std::vector<std::pair<int, config::CanHoming>> plan;
  for (int j = 0; j < hal::kNumJoints; ++j) {
    if (a.joint != 0 && a.joint != j + 1) {
      continue;
    }
    config::CanHoming h = bus.nodes[static_cast<std::size_t>(j)].homing;
    if (a.method != 0) {
      if (h.kind == config::CanHomingKind::none && a.method != 35 && a.method != 37) {
        throw UsageError("drives home: --method " + std::to_string(a.method) +
                         " moves the axis and needs speed_switch, speed_zero and acceleration "
                         "from a `homing:` entry of joint " +
                         std::to_string(j + 1) +
                         " in the bus file; without one only 35 or 37 (home on the current "
                         "position) can be asked for");
      }
      h.kind = config::CanHomingKind::cia402;
      h.method = a.method;
    }
    if (h.kind == config::CanHomingKind::none) {
      if (a.joint != 0) {
        throw UsageError("drives home: joint " + std::to_string(a.joint) +
                         " has homing: none in the bus file (an absolute encoder: its position is "
                         "checked at start-up instead). Homing never runs unless configured or "
                         "asked for: add --method 37 to take the current position as home");
      }
      continue;
    }
    plan.emplace_back(j, h);
  }
  if (plan.empty()) {
    throw UsageError(
        "drives home: no joint has homing configured in the bus file (every joint is homing: "
        "none); name one with --joint N --method M to home it anyway");
  }
  json out{{"action", "home"}};
  std::string error = bring_up_to_switched_on(*hw);
  if (error.empty()) {
    if (hal::Status s = hw->enable_operation(); !s.ok) {
      error = s.message;
    }
  }
  json homed = json::array();
  for (const auto& [j, h] : plan) {
    if (!error.empty()) {
      break;
    }
    const std::int32_t before = hw->node_stats(j).position_counts;
    if (hal::Status s = hw->home(j, h); !s.ok) {
      error = s.message;
      break;
    }
    homed.push_back({{"joint", j + 1},
                     {"node", bus.nodes[static_cast<std::size_t>(j)].node_id},
                     {"method", h.method},
                     {"position_before_counts", before},
                     {"position_after_counts", hw->node_stats(j).position_counts}});
  }
  out["homed"] = homed;
  out["nodes"] = action_nodes_json(*hw);
  drives_disable_at_end(*hw, error);
  out["disabled"] = true;
  out["states_at_end"] = drives_states_at_end(*hw);
  return finish_drives_action(options, out, error);
}

void add_drives_joint_option(CLI::App& app, DrivesActionOptions& a) {
  app.add_option("--joint", a.joint, "only this joint (1..6; default: every joint)")
      ->check(integer_in(1, 6));
}

const DrivesRegistrar drives_enable_registrar{
    "enable",
    "configure every drive, switch on, enable (refused with STO active), hold, then disable",
    [](CLI::App& app, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      auto a = std::make_shared<DrivesActionOptions>();
      app.add_option("--hold", a->hold_s,
                     "hold the position this many seconds while enabled (default 0)")
          ->check(real_in(0.0, 3600.0, "s"));
      return [opt, a] { return run_drives_enable(*opt, *a); };
    }};

const DrivesRegistrar drives_disable_registrar{
    "disable", "disable voltage to every configured drive (by SDO), then NMT pre-operational",
    [](CLI::App& /*app*/, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      return [opt] { return run_drives_disable(*opt); };
    }};

const DrivesRegistrar drives_reset_fault_registrar{
    "reset-fault", "fault reset (controlword bit 7 edge) of the drives in fault",
    [](CLI::App& app, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      auto a = std::make_shared<DrivesActionOptions>();
      add_drives_joint_option(app, *a);
      return [opt, a] { return run_drives_reset_fault(*opt, *a); };
    }};

const DrivesRegistrar drives_home_registrar{
    "home", "CiA 402 homing of the joints with `homing:` in the bus file (or --joint N --method M)",
    [](CLI::App& app, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      auto a = std::make_shared<DrivesActionOptions>();
      add_drives_joint_option(app, *a);
      app.add_option("--method", a->method,
                     "homing method 0x6098 (35/37: the current position is home; others need "
                     "the speeds of a `homing:` entry)")
          ->check(integer_in(1, 37));
      return [opt, a] { return run_drives_home(*opt, *a); };
    }};

}  // namespace
}  // namespace kr210::cli
