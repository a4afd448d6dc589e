// CanHardware: construction (PDO tables from can.yaml), statistics and the helpers the other
// parts share. Bring-up is in can_bringup.cpp, the cycle in can_cyclic.cpp, the fault reactions in
// can_faults.cpp.
#include "can_internal.hpp"
#include "kr210/can_backend/error_names.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

namespace kr210::can_backend {

namespace detail {

using canopen::NmtState;

std::string hex(std::uint32_t value, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%0*X", digits, value);
  return buf;
}

std::string object_name(std::uint16_t index, std::uint8_t sub) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%04X:%02X", index, sub);
  return buf;
}

const char* abort_text(std::uint32_t code) {
  return names::sdo_abort_name(code);  // the one table (error_names.hpp)
}

const char* nmt_text(NmtState s) noexcept {
  switch (s) {
    case NmtState::boot_up:
      return "boot-up";
    case NmtState::stopped:
      return "stopped";
    case NmtState::operational:
      return "operational";
    case NmtState::pre_operational:
      return "pre-operational";
  }
  return "unknown";
}

std::uint32_t size_mask(std::uint8_t size) {
  return size >= 4 ? 0xFFFFFFFFu : (1u << (8 * size)) - 1u;
}

/// 0x60C2: the period as value * 10^exponent s with value 1..255 (CiA 402 interpolation period).
std::pair<std::uint8_t, std::int8_t> interpolation_period(double rate_hz) {
  const double period_s = 1.0 / rate_hz;
  for (int exponent = -3; exponent >= -6; --exponent) {
    const double v = period_s * std::pow(10.0, -exponent);
    const double r = std::round(v);
    if (r >= 1.0 && r <= 255.0 && std::abs(v - r) < 1e-6 * r) {
      return {static_cast<std::uint8_t>(r), static_cast<std::int8_t>(exponent)};
    }
  }
  throw std::runtime_error(
      "can: rate_hz " + std::to_string(rate_hz) +
      " gives a period that the interpolation period 0x60C2 (1..255 x 10^-3.."
      "10^-6 s) cannot express; choose a rate with a whole period in ms or us");
}

hal::DriveStatus drive_status(cia402::State s) noexcept {
  switch (s) {
    case cia402::State::operation_enabled:
      return hal::DriveStatus::enabled;
    case cia402::State::fault:
    case cia402::State::fault_reaction_active:
      return hal::DriveStatus::fault;
    case cia402::State::unknown:
      return hal::DriveStatus::unknown;
    default:
      return hal::DriveStatus::disabled;
  }
}

}  // namespace detail

const char* to_string(CanFault f) noexcept {
  switch (f) {
    case CanFault::none:
      return "none";
    case CanFault::heartbeat_lost:
      return "heartbeat_lost";
    case CanFault::nmt_state:
      return "nmt_state";
    case CanFault::emcy:
      return "emcy";
    case CanFault::drive_fault:
      return "drive_fault";
    case CanFault::drive_disabled:
      return "drive_disabled";
    case CanFault::tpdo_missing:
      return "tpdo_missing";
    case CanFault::bus_off:
      return "bus_off";
    case CanFault::send_failed:
      return "send_failed";
    case CanFault::receive_failed:
      return "receive_failed";
    case CanFault::position_overflow:
      return "position_overflow";
    case CanFault::not_active:
      return "not_active";
  }
  return "unknown";
}

CanHardware::CanHardware(config::CanConfig config, CanHardwareOptions options)
    : config_(std::move(config)), options_(options) {
  joint_of_node_.fill(-1);
  for (int j = 0; j < hal::kNumJoints; ++j) {
    const config::CanNodeConfig& nc = config_.nodes[static_cast<std::size_t>(j)];
    if (nc.node_id < 1 || nc.node_id > canopen::kMaxNodeId) {
      throw std::invalid_argument("can: joint A" + std::to_string(j + 1) + " has node id " +
                                  std::to_string(nc.node_id) + ", allowed 1..127");
    }
    if (joint_of_node_[static_cast<std::size_t>(nc.node_id)] >= 0) {
      throw std::invalid_argument("can: node id " + std::to_string(nc.node_id) +
                                  " is used by two joints");
    }
    Node& node = nodes_[static_cast<std::size_t>(j)];
    node.joint = j;
    node.id = static_cast<canopen::NodeId>(nc.node_id);
    node.scale = make_joint_scale(nc);
    node.stats.node_id = nc.node_id;
    node.machine =
        cia402::DriveStateMachine(std::chrono::milliseconds(config_.transition_timeout_ms));
    joint_of_node_[static_cast<std::size_t>(nc.node_id)] = static_cast<std::int8_t>(j);

    auto build = [&](const std::vector<config::CanPdoConfig>& list, std::array<Pdo, 4>& out,
                     int& count, bool transmit) {
      if (list.size() > out.size()) {
        throw std::invalid_argument("can: at most 4 " + std::string(transmit ? "TPDOs" : "RPDOs"));
      }
      count = 0;
      for (const config::CanPdoConfig& pc : list) {
        Pdo& pdo = out[static_cast<std::size_t>(count++)];
        pdo.number = pc.number;
        pdo.cob_id = transmit ? canopen::cob_tpdo(pc.number, node.id)
                              : canopen::cob_rpdo(pc.number, node.id);
        pdo.mapping = {};
        for (std::size_t e = 0; e < pc.entries.size(); ++e) {
          const config::CanPdoEntry& entry = pc.entries[e];
          if (!pdo.mapping.add(entry.index, entry.sub, entry.bits)) {
            throw std::invalid_argument("can: too many entries in PDO " +
                                        std::to_string(pc.number));
          }
          Field f = Field::other;
          switch (entry.index) {
            case cia402::kObjStatusword:
              f = Field::statusword;
              break;
            case cia402::kObjPositionActual:
              f = Field::position_actual;
              break;
            case cia402::kObjVelocityActual:
              f = Field::velocity_actual;
              break;
            case cia402::kObjControlword:
              f = Field::controlword;
              break;
            case cia402::kObjTargetPosition:
              f = Field::target_position;
              break;
            case 0x60FF:
              f = Field::target_velocity;
              break;
            case detail::kObjDigitalOutputs:
              f = entry.sub == 1 ? Field::digital_outputs : Field::other;
              break;
            default:
              break;
          }
          pdo.fields[e] = f;
        }
        if (canopen::validate(pdo.mapping, config_.fd) != canopen::Status::ok) {
          throw std::invalid_argument("can: PDO " + std::to_string(pc.number) + " mapping of " +
                                      std::to_string(pdo.mapping.total_bits()) +
                                      " bits does not fit a " +
                                      (config_.fd ? "CAN FD" : "classical") + " frame");
        }
      }
    };
    build(config_.tpdo, node.tpdo, node.tpdo_count, true);
    build(config_.rpdo, node.rpdo, node.rpdo_count, false);
  }
  gripper_state_.done = true;  // no gripper on the drive bus

  if (options_.control_period.count() > 0) {
    const double control_s = std::chrono::duration<double>(options_.control_period).count();
    const double bus_s = 1.0 / config_.rate_hz;
    if (control_s >= bus_s) {
      config_.rate_hz = 1.0 / control_s;  // a slower bus always fits
    } else {
      const double ratio = bus_s / control_s;
      bus_divider_ = static_cast<int>(std::lround(ratio));
      if (std::abs(ratio - bus_divider_) > 0.01 * ratio) {
        throw std::invalid_argument(
            "can: the control period " + std::to_string(control_s * 1e3) +
            " ms does not divide the bus period " + std::to_string(bus_s * 1e3) +
            " ms (rate_hz in can.yaml); choose rates whose ratio is a whole number");
      }
    }
  }
}

CanHardware::~CanHardware() {
  if (active_ || switched_on_) {
    (void)deactivate();
  }
  stop_heartbeat_bridge();
}

std::string CanHardware::node_name(const Node& node) const {
  return "node " + std::to_string(node.id) + " (joint A" + std::to_string(node.joint + 1) + ")";
}

CanBusStats CanHardware::stats() const noexcept {
  CanBusStats s = stats_;
  if (bus_) {
    s.socket = bus_->counters();
  }
  return s;
}

}  // namespace kr210::can_backend
