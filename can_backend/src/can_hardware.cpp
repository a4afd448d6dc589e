#include "kr210/can_backend/can_hardware.hpp"

#include "kr210/can_backend/busload.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <thread>
#include <utility>

namespace kr210::can_backend {

namespace {

using canopen::CobClass;
using canopen::NmtCommand;
using canopen::NmtState;
using canopen::SdoKind;
using canopen::SdoMessage;
using Clock = std::chrono::steady_clock;

constexpr std::uint32_t kPdoInvalid = 0x80000000u;  // COB-ID bit 31: PDO not valid
constexpr std::uint16_t kObjDeviceType = 0x1000;
constexpr std::uint16_t kObjHeartbeatProducer = 0x1017;
constexpr std::uint8_t kModeCsp = 8;
constexpr std::uint32_t kSupportsCsp = 1u << 7;  // 0x6502 bit 7
constexpr int kMaxFramesPerDrain = 512;          // bounds the time one read spends draining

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
  switch (static_cast<canopen::SdoAbort>(code)) {
    case canopen::SdoAbort::toggle_bit:
      return "toggle bit not alternated";
    case canopen::SdoAbort::timeout:
      return "SDO protocol timed out";
    case canopen::SdoAbort::bad_command:
      return "command specifier not valid";
    case canopen::SdoAbort::out_of_memory:
      return "out of memory";
    case canopen::SdoAbort::unsupported_access:
      return "unsupported access to an object";
    case canopen::SdoAbort::write_only:
      return "object is write only";
    case canopen::SdoAbort::read_only:
      return "object is read only";
    case canopen::SdoAbort::no_object:
      return "object does not exist";
    case canopen::SdoAbort::cannot_map:
      return "object cannot be mapped to the PDO";
    case canopen::SdoAbort::pdo_too_long:
      return "mapped objects exceed the PDO length";
    case canopen::SdoAbort::incompatible:
      return "general parameter incompatibility";
    case canopen::SdoAbort::hardware:
      return "hardware error";
    case canopen::SdoAbort::length_mismatch:
      return "data type length does not match";
    case canopen::SdoAbort::length_too_high:
      return "data type length too high";
    case canopen::SdoAbort::length_too_low:
      return "data type length too low";
    case canopen::SdoAbort::no_subindex:
      return "sub-index does not exist";
    case canopen::SdoAbort::value_range:
      return "value out of range";
    case canopen::SdoAbort::value_too_high:
      return "value too high";
    case canopen::SdoAbort::value_too_low:
      return "value too low";
    case canopen::SdoAbort::general:
      return "general error";
    case canopen::SdoAbort::cannot_store:
      return "data cannot be stored";
    case canopen::SdoAbort::device_state:
      return "not possible in the present device state";
    case canopen::SdoAbort::none:
      break;
  }
  return "unknown abort code";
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

}  // namespace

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
  if (active_) {
    (void)deactivate();
  }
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

template <typename... Args>
void CanHardware::latch(CanFault fault, int joint, const char* format, Args... args) noexcept {
  if (fault_ != CanFault::none) {
    return;  // the first reason is the one that counts
  }
  fault_ = fault;
  fault_joint_ = joint;
  set_error(format, args...);
}

// ---- set-up -----------------------------------------------------------------------------------

void CanHardware::open_socket() {
  SocketCanOptions o;
  o.interface = config_.interface;
  o.fd = config_.fd;
  o.require_fd = config_.fd;
  o.receive_buffer_bytes = options_.receive_buffer_bytes;
  for (const Node& node : nodes_) {
    for (int p = 0; p < node.tpdo_count; ++p) {
      o.filters.push_back({node.tpdo[static_cast<std::size_t>(p)].cob_id, kStdIdMask, false});
    }
    o.filters.push_back({canopen::cob_emcy(node.id), kStdIdMask, false});
    o.filters.push_back({canopen::cob_heartbeat(node.id), kStdIdMask, false});
    o.filters.push_back({canopen::cob_sdo_tx(node.id), kStdIdMask, false});
  }
  auto opened = SocketCan::open(o);
  if (!opened) {
    throw std::runtime_error("can: " + opened.error);
  }
  bus_ = std::move(*opened.socket);
}

void CanHardware::send_or_throw(const Frame& frame, const char* what) {
  const TxResult r = bus_->send(frame);
  if (r != TxResult::ok) {
    throw std::runtime_error(std::string("can: sending ") + what + " on " + config_.interface +
                             " failed: " + to_string(r) + " (errno " +
                             std::to_string(bus_->last_errno()) + ")");
  }
}

void CanHardware::send_nmt(NmtCommand command, canopen::NodeId node) {
  Frame f;
  if (canopen::encode_nmt(command, node, f) != canopen::Status::ok) {
    throw std::logic_error("can: NMT encode failed");
  }
  send_or_throw(f, "an NMT command");
}

SdoMessage CanHardware::sdo_transfer(const Node& node, const SdoMessage& request) {
  Frame req;
  if (canopen::encode_sdo_request(request, req) != canopen::Status::ok) {
    throw std::logic_error("can: SDO encode failed for " + object_name(request.index, request.sub));
  }
  const bool upload = request.kind == SdoKind::upload_request;
  const auto timeout = std::chrono::milliseconds(config_.sdo_timeout_ms);
  const auto t0 = Clock::now();
  for (int attempt = 0; attempt < options_.sdo_attempts; ++attempt) {
    send_or_throw(req, "an SDO request");
    const auto deadline = Clock::now() + timeout;
    for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
      if (!bus_->wait_readable(deadline - now)) {
        continue;
      }
      Frame f;
      std::chrono::nanoseconds stamp{};
      for (RxResult r = bus_->receive(f, stamp); r != RxResult::none; r = bus_->receive(f, stamp)) {
        if (r == RxResult::failed) {
          throw std::runtime_error("can: receiving on " + config_.interface + " failed (errno " +
                                   std::to_string(bus_->last_errno()) + ")");
        }
        const auto elapsed = std::chrono::duration_cast<hal::Duration>(Clock::now() - t0);
        if (r == RxResult::frame && !is_extended(f) && f.id == canopen::cob_sdo_tx(node.id)) {
          SdoMessage m;
          if (canopen::decode_sdo_response(f, m) != canopen::Status::ok) {
            ++stats_.malformed;
            continue;
          }
          const bool matches =
              m.index == request.index && m.sub == request.sub &&
              (m.kind == SdoKind::abort ||
               m.kind == (upload ? SdoKind::upload_response : SdoKind::download_response));
          if (matches) {
            return m;
          }
          continue;  // a late answer to an earlier attempt
        }
        handle_frame(f, elapsed);
        if (fault_ == CanFault::bus_off) {
          throw std::runtime_error(std::string("can: ") + error_message());
        }
      }
    }
  }
  throw std::runtime_error(
      "can: " + node_name(node) + " does not answer: no SDO response to " +
      (upload ? "the read of " : "the write of ") + object_name(request.index, request.sub) +
      " within " + std::to_string(config_.sdo_timeout_ms) + " ms (" +
      std::to_string(options_.sdo_attempts) +
      " attempts). Check the node id, the bit rate, the wiring and that the drive is powered.");
}

std::uint32_t CanHardware::sdo_read(const Node& node, std::uint16_t index, std::uint8_t sub) {
  const SdoMessage m = sdo_transfer(node, canopen::sdo_read(node.id, index, sub));
  if (m.kind == SdoKind::abort) {
    throw std::runtime_error("can: " + node_name(node) + ": SDO read of " +
                             object_name(index, sub) + " aborted with " + hex(m.value, 8) + " (" +
                             abort_text(m.value) + ")");
  }
  return m.value;
}

void CanHardware::sdo_write(const Node& node, std::uint16_t index, std::uint8_t sub,
                            std::uint8_t size, std::uint32_t value, bool check_readback) {
  const SdoMessage m = sdo_transfer(node, canopen::sdo_write(node.id, index, sub, size, value));
  if (m.kind == SdoKind::abort) {
    throw std::runtime_error("can: " + node_name(node) + ": SDO write of " +
                             object_name(index, sub) + " = " + hex(value, 2 * size) +
                             " aborted with " + hex(m.value, 8) + " (" + abort_text(m.value) + ")");
  }
  if (check_readback) {
    const std::uint32_t back = sdo_read(node, index, sub) & size_mask(size);
    if (back != (value & size_mask(size))) {
      throw std::runtime_error("can: " + node_name(node) + ": " + object_name(index, sub) +
                               " reads back " + hex(back, 2 * size) + " after writing " +
                               hex(value, 2 * size));
    }
  }
}

void CanHardware::configure_node(Node& node) {
  // The first request tells a missing drive from a misconfigured one.
  (void)sdo_read(node, kObjDeviceType, 0);

  const SdoMessage modes =
      sdo_transfer(node, canopen::sdo_read(node.id, cia402::kObjSupportedModes, 0));
  if (modes.kind == SdoKind::upload_response && (modes.value & kSupportsCsp) == 0) {
    throw std::runtime_error("can: " + node_name(node) +
                             " does not support cyclic synchronous position mode (0x6502 = " +
                             hex(modes.value, 8) + ")");
  }
  sdo_write(node, cia402::kObjModesOfOperation, 0, 1, kModeCsp);

  const auto [period_value, period_exponent] = interpolation_period(config_.rate_hz);
  sdo_write(node, cia402::kObjInterpolationPeriod, 1, 1, period_value);
  sdo_write(node, cia402::kObjInterpolationPeriod, 2, 1,
            static_cast<std::uint8_t>(period_exponent));

  // Each PDO: disable, clear the mapping, write the entries, set the count, the transmission
  // type, then enable. PDOs we do not use are disabled so they put nothing on the bus.
  auto configure_pdos = [&](const std::array<Pdo, 4>& pdos, int count, bool transmit,
                            const std::vector<config::CanPdoConfig>& list) {
    const std::uint16_t comm_base = transmit ? 0x1800 : 0x1400;
    const std::uint16_t map_base = transmit ? 0x1A00 : 0x1600;
    for (int number = 1; number <= 4; ++number) {
      const auto comm = static_cast<std::uint16_t>(comm_base + number - 1);
      const auto map = static_cast<std::uint16_t>(map_base + number - 1);
      const std::uint32_t default_cob =
          transmit ? canopen::cob_tpdo(number, node.id) : canopen::cob_rpdo(number, node.id);
      const Pdo* pdo = nullptr;
      const config::CanPdoConfig* pc = nullptr;
      for (int i = 0; i < count; ++i) {
        if (pdos[static_cast<std::size_t>(i)].number == number) {
          pdo = &pdos[static_cast<std::size_t>(i)];
          pc = &list[static_cast<std::size_t>(i)];
        }
      }
      sdo_write(node, comm, 1, 4, kPdoInvalid | default_cob);
      if (pdo == nullptr) {
        continue;
      }
      sdo_write(node, map, 0, 1, 0);
      const auto entries = pdo->mapping.view();
      for (std::size_t e = 0; e < entries.size(); ++e) {
        const std::uint32_t v = static_cast<std::uint32_t>(entries[e].index) << 16 |
                                static_cast<std::uint32_t>(entries[e].sub) << 8 | entries[e].bits;
        sdo_write(node, map, static_cast<std::uint8_t>(e + 1), 4, v);
      }
      sdo_write(node, map, 0, 1, static_cast<std::uint32_t>(entries.size()));
      sdo_write(node, comm, 2, 1, static_cast<std::uint32_t>(pc->transmission_type));
      sdo_write(node, comm, 1, 4, pdo->cob_id);
    }
  };
  configure_pdos(node.rpdo, node.rpdo_count, false, config_.rpdo);
  configure_pdos(node.tpdo, node.tpdo_count, true, config_.tpdo);

  sdo_write(node, kObjHeartbeatProducer, 0, 2,
            static_cast<std::uint32_t>(config_.heartbeat_producer_ms));
}

hal::Status CanHardware::configure() {
  clear_error();
  fault_ = CanFault::none;
  fault_joint_ = -1;
  configured_ = false;
  try {
    const BusloadResult load = busload(config_);
    if (!load.fits) {
      char buf[256];
      std::snprintf(buf, sizeof(buf),
                    "can: the drive cycle needs %.0f %% of the bus (%d frames, %.0f us per %.0f us "
                    "cycle at %.0f Hz, %.0f kbit/s): lower rate_hz, map fewer PDOs or use CAN FD",
                    load.load * 100.0, load.frames_per_cycle, load.bus_time_per_cycle_s * 1e6,
                    load.cycle_period_s * 1e6, config_.rate_hz,
                    static_cast<double>(config_.bitrate) / 1e3);
      return hal::Status::failure(buf);
    }
    if (!bus_) {
      open_socket();
    }
    // PDO configuration needs the drives out of Operational.
    send_nmt(NmtCommand::enter_pre_operational, 0);
    for (Node& node : nodes_) {
      configure_node(node);
    }
  } catch (const std::exception& e) {
    return hal::Status::failure(e.what());
  }
  configured_ = true;
  return hal::Status::success();
}

void CanHardware::setup_cycle(hal::Duration now, bool /*enabling*/) {
  drain(now);
  for (Node& node : nodes_) {
    std::uint16_t controlword = cia402::cw::kDisableVoltage;
    if (node.have_status) {
      controlword = node.machine.update(node.stats.statusword, now).controlword;
    }
    send_rpdos(node, controlword, node.stats.position_counts, 0);
  }
  (void)send_sync();
}

template <typename Done>
bool CanHardware::run_setup_cycles(Done&& done, std::chrono::nanoseconds timeout) {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / config_.rate_hz));
  const auto t0 = Clock::now();
  auto next = t0;
  for (;;) {
    const auto now = std::chrono::duration_cast<hal::Duration>(Clock::now() - t0);
    setup_cycle(now, true);
    if (done(now)) {
      return true;
    }
    if (now > timeout) {
      return false;
    }
    // A period missed (the thread was descheduled) is skipped, not caught up in a burst.
    const auto after = Clock::now();
    next += period;
    while (next <= after) {
      next += period;
    }
    std::this_thread::sleep_until(next);
  }
}

hal::Status CanHardware::activate() {
  if (!configured_ || !bus_) {
    return hal::Status::failure("can: activate before a successful configure");
  }
  clear_error();
  fault_ = CanFault::none;
  fault_joint_ = -1;
  monitoring_ = false;
  std::array<bool, hal::kNumJoints> reset_tried{};
  std::string failure;
  try {
    for (Node& node : nodes_) {
      node.have_status = false;
      node.have_position = false;
      node.stats.state = cia402::State::unknown;
      for (Pdo& p : node.tpdo) {
        p.fresh = false;
        p.missed = 0;
      }
      node.machine.request(cia402::Target::enabled, hal::Duration{0});
      send_nmt(NmtCommand::start, node.id);
    }
    const auto first_tpdo = std::chrono::duration_cast<hal::Duration>(options_.first_tpdo_timeout);
    const auto limit = first_tpdo + 4 * std::chrono::milliseconds(config_.transition_timeout_ms) +
                       std::chrono::seconds(1);
    const bool ok = run_setup_cycles(
        [&](hal::Duration now) {
          if (fault_ == CanFault::bus_off || fault_ == CanFault::send_failed ||
              fault_ == CanFault::receive_failed) {
            failure = std::string("can: ") + error_message();
            return true;
          }
          int reached = 0;
          for (Node& node : nodes_) {
            const auto j = static_cast<std::size_t>(node.joint);
            if (!node.have_status || !node.have_position) {
              if (now > first_tpdo) {
                failure =
                    "can: " + node_name(node) + " sent no TPDO within " +
                    std::to_string(options_.first_tpdo_timeout.count()) + " ms after NMT start (" +
                    (node.stats.nmt_seen ? std::string("NMT state ") + nmt_text(node.stats.nmt)
                                         : std::string("no heartbeat seen")) +
                    "): check its PDO mapping and transmission type";
                return true;
              }
              continue;
            }
            const cia402::State state = node.machine.state();
            const bool faulted =
                state == cia402::State::fault || state == cia402::State::fault_reaction_active;
            if (node.machine.target() == cia402::Target::fault_reset && !faulted &&
                state == cia402::State::switch_on_disabled) {
              node.machine.request(cia402::Target::enabled, now);
              continue;
            }
            if (faulted && node.machine.target() == cia402::Target::enabled) {
              if (reset_tried[j]) {
                failure = "can: " + node_name(node) +
                          " is in fault and stays there after a fault "
                          "reset (statusword " +
                          hex(node.stats.statusword, 4) + ", last EMCY " +
                          hex(node.stats.last_emcy_code, 4) + ")";
                return true;
              }
              reset_tried[j] = true;
              node.machine.request(cia402::Target::fault_reset, now);
              continue;
            }
            if (node.machine.stuck_state() != cia402::State::unknown ||
                (node.machine.target() == cia402::Target::enabled &&
                 state != cia402::State::operation_enabled &&
                 now > limit - std::chrono::seconds(1))) {
              const cia402::State stuck = node.machine.stuck_state() != cia402::State::unknown
                                              ? node.machine.stuck_state()
                                              : state;
              failure = "can: " + node_name(node) +
                        " refuses to enable: CiA 402 transition timed "
                        "out in state '" +
                        cia402::to_string(stuck) + "' (statusword " +
                        hex(node.stats.statusword, 4) + ", controlword sent " +
                        hex(node.machine.last_controlword(), 4) + ", timeout " +
                        std::to_string(config_.transition_timeout_ms) + " ms)";
              return true;
            }
            if (state == cia402::State::operation_enabled &&
                node.machine.target() == cia402::Target::enabled) {
              ++reached;
            }
          }
          return reached == hal::kNumJoints;
        },
        limit);
    if (!ok && failure.empty()) {
      failure = "can: the drives did not all reach Operation enabled in time";
    }
  } catch (const std::exception& e) {
    failure = e.what();
  }
  if (!failure.empty()) {
    // Leave the drives powerless rather than half enabled.
    try {
      send_nmt(NmtCommand::enter_pre_operational, 0);
    } catch (const std::exception&) {
    }
    return hal::Status::failure(failure);
  }

  // Nothing jumps: the measured position is the first command.
  for (const Node& node : nodes_) {
    const auto j = node.joint;
    state_.position_rad[j] = counts_to_position(node.scale, node.stats.position_counts);
    state_.velocity_rad_s[j] = counts_to_velocity(node.scale, node.stats.velocity_counts_s);
    state_.drive[static_cast<std::size_t>(j)] = drive_status(node.stats.state);
    command_.position_rad[j] = state_.position_rad[j];
    command_.velocity_ff_rad_s[j] = 0.0;
  }
  for (Node& node : nodes_) {
    for (Pdo& p : node.tpdo) {
      p.fresh = false;
      p.missed = 0;
    }
  }
  gripper_state_ = {};
  gripper_state_.done = true;
  clear_error();
  fault_ = CanFault::none;
  fault_joint_ = -1;
  syncs_at_last_read_ = syncs_sent_;
  writes_in_cycle_ = 0;
  gripper_action_ = hal::GripperAction::hold;
  first_read_ = true;
  monitoring_ = true;
  active_ = true;
  return hal::Status::success();
}

hal::Status CanHardware::deactivate() {
  monitoring_ = false;
  active_ = false;
  if (!bus_) {
    return hal::Status::success();
  }
  std::string failure;
  try {
    for (Node& node : nodes_) {
      node.machine.request(cia402::Target::disabled, hal::Duration{0});
    }
    const bool ok = run_setup_cycles(
        [&](hal::Duration) {
          for (const Node& node : nodes_) {
            if (node.have_status && node.machine.state() != cia402::State::switch_on_disabled &&
                node.machine.state() != cia402::State::fault) {
              return false;
            }
          }
          return true;
        },
        std::chrono::milliseconds(config_.transition_timeout_ms));
    if (!ok) {
      failure = "can: not every drive reached Switch on disabled:";
      for (const Node& node : nodes_) {
        if (node.machine.state() != cia402::State::switch_on_disabled) {
          failure +=
              " " + node_name(node) + " in '" + cia402::to_string(node.machine.state()) + "'";
        }
      }
    }
    send_nmt(NmtCommand::enter_pre_operational, 0);
  } catch (const std::exception& e) {
    failure = e.what();
  }
  return failure.empty() ? hal::Status::success() : hal::Status::failure(failure);
}

hal::Status CanHardware::shutdown() {
  hal::Status status = hal::Status::success();
  if (active_) {
    status = deactivate();
  }
  bus_.reset();
  configured_ = false;
  return status;
}

// ---- cycle ------------------------------------------------------------------------------------

void CanHardware::handle_tpdo(Node& node, int pdo_number, const Frame& frame,
                              hal::Duration /*now*/) noexcept {
  for (int p = 0; p < node.tpdo_count; ++p) {
    Pdo& pdo = node.tpdo[static_cast<std::size_t>(p)];
    if (pdo.number != pdo_number) {
      continue;
    }
    canopen::PdoValues values{};
    if (canopen::decode_pdo(frame, pdo.cob_id, pdo.mapping, values) != canopen::Status::ok) {
      ++stats_.malformed;
      return;
    }
    const auto entries = pdo.mapping.view();
    for (std::size_t e = 0; e < entries.size(); ++e) {
      switch (pdo.fields[e]) {
        case Field::statusword:
          node.stats.statusword = static_cast<std::uint16_t>(values[e]);
          node.stats.state = cia402::decode_statusword(node.stats.statusword);
          node.have_status = true;
          break;
        case Field::position_actual:
          node.stats.position_counts =
              static_cast<std::int32_t>(canopen::sign_extend(values[e], entries[e].bits));
          node.have_position = true;
          break;
        case Field::velocity_actual:
          node.stats.velocity_counts_s =
              static_cast<std::int32_t>(canopen::sign_extend(values[e], entries[e].bits));
          break;
        default:
          break;
      }
    }
    pdo.fresh = true;
    ++node.stats.tpdos;
    return;
  }
  ++stats_.unknown;  // a TPDO number we did not configure
}

void CanHardware::handle_frame(const Frame& frame, hal::Duration now) noexcept {
  if (is_error(frame)) {
    ++stats_.bus_errors;
    const BusError e = decode_bus_error(frame);
    if (e.bus_off) {
      latch(CanFault::bus_off, -1, "bus %s: bus-off reported by the CAN controller",
            config_.interface.c_str());
    } else if (e.error_passive || e.error_warning) {
      ++stats_.bus_warnings;
    }
    return;
  }
  if (is_extended(frame) || is_rtr(frame)) {
    ++stats_.unknown;
    return;
  }
  const canopen::CobInfo cob = canopen::classify(frame.id);
  const int joint = cob.node <= canopen::kMaxNodeId ? joint_of_node_[cob.node] : -1;
  if (joint < 0) {
    ++stats_.unknown;
    return;
  }
  Node& node = nodes_[static_cast<std::size_t>(joint)];
  switch (cob.cls) {
    case CobClass::tpdo:
      handle_tpdo(node, cob.pdo, frame, now);
      break;
    case CobClass::heartbeat: {
      canopen::Heartbeat hb;
      if (canopen::decode_heartbeat(frame, hb) != canopen::Status::ok) {
        ++stats_.malformed;
        break;
      }
      ++node.stats.heartbeats;
      node.stats.nmt = hb.state;
      node.stats.nmt_seen = true;
      node.last_heartbeat = now;
      if (monitoring_ && hb.state != NmtState::operational) {
        latch(CanFault::nmt_state, joint,
              "node %d (joint A%d): reports NMT state %s while active (reset or stopped)",
              int{node.id}, joint + 1, nmt_text(hb.state));
      }
      break;
    }
    case CobClass::emcy: {
      canopen::Emcy emcy;
      if (canopen::decode_emcy(frame, emcy) != canopen::Status::ok) {
        ++stats_.malformed;
        break;
      }
      ++node.stats.emcys;
      node.stats.last_emcy_code = emcy.error_code;
      if (monitoring_ && emcy.error_code != 0) {
        latch(CanFault::emcy, joint,
              "node %d (joint A%d): EMCY error code 0x%04X, error register 0x%02X", int{node.id},
              joint + 1, unsigned{emcy.error_code}, unsigned{emcy.error_register});
      }
      break;
    }
    default:
      ++stats_.unknown;  // late SDO answers and anything else on our filters
      break;
  }
}

void CanHardware::drain(hal::Duration now) noexcept {
  Frame f;
  std::chrono::nanoseconds stamp{};
  for (int i = 0; i < kMaxFramesPerDrain; ++i) {
    const RxResult r = bus_->receive(f, stamp);
    if (r == RxResult::none) {
      return;
    }
    if (r == RxResult::failed) {
      latch(CanFault::receive_failed, -1, "bus %s: receive failed (errno %d)",
            config_.interface.c_str(), bus_->last_errno());
      return;
    }
    handle_frame(f, now);
  }
}

void CanHardware::send_rpdos(Node& node, std::uint16_t controlword, std::int32_t target,
                             std::int32_t velocity) noexcept {
  for (int p = 0; p < node.rpdo_count; ++p) {
    const Pdo& pdo = node.rpdo[static_cast<std::size_t>(p)];
    canopen::PdoValues values{};
    const auto entries = pdo.mapping.view();
    for (std::size_t e = 0; e < entries.size(); ++e) {
      switch (pdo.fields[e]) {
        case Field::controlword:
          values[e] = controlword;
          break;
        case Field::target_position:
          values[e] = static_cast<std::uint32_t>(target);
          break;
        case Field::target_velocity:
          values[e] = static_cast<std::uint32_t>(velocity);
          break;
        default:
          values[e] = 0;
          break;
      }
    }
    Frame f;
    if (canopen::encode_pdo(pdo.cob_id, pdo.mapping, values, config_.fd, f) !=
        canopen::Status::ok) {
      ++stats_.malformed;
      continue;
    }
    const TxResult r = bus_->send(f);
    if (r == TxResult::would_block) {
      ++stats_.tx_would_block;
    } else if (r != TxResult::ok) {
      latch(CanFault::send_failed, -1, "bus %s: sending the RPDO of node %d failed (%s, errno %d)",
            config_.interface.c_str(), int{node.id}, to_string(r), bus_->last_errno());
    }
  }
  node.stats.target_counts = target;
}

bool CanHardware::send_sync() noexcept {
  Frame f;
  if (canopen::encode_sync(0, f) != canopen::Status::ok) {
    return false;
  }
  const TxResult r = bus_->send(f);
  if (r == TxResult::ok) {
    ++syncs_sent_;
    ++stats_.cycles;
    return true;
  }
  if (r == TxResult::would_block) {
    ++stats_.tx_would_block;
  } else {
    latch(CanFault::send_failed, -1, "bus %s: sending SYNC failed (%s, errno %d)",
          config_.interface.c_str(), to_string(r), bus_->last_errno());
  }
  return false;
}

hal::ReturnType CanHardware::read(hal::Duration time, hal::Duration /*period*/) noexcept {
  if (!active_ || !bus_) {
    latch(CanFault::not_active, -1, "can: read before activate");
    return hal::ReturnType::error;
  }
  drain(time);
  if (first_read_) {
    for (Node& node : nodes_) {
      node.last_heartbeat = time;
    }
    first_read_ = false;
  }
  const bool synced = syncs_sent_ != syncs_at_last_read_;
  syncs_at_last_read_ = syncs_sent_;
  const bool heartbeat_check =
      config_.heartbeat_producer_ms > 0 && config_.heartbeat_consumer_ms > 0;
  const hal::Duration consumer = std::chrono::milliseconds(config_.heartbeat_consumer_ms);
  bool any_late = false;
  bool any_fresh = false;
  for (Node& node : nodes_) {
    const int j = node.joint;
    for (int p = 0; p < node.tpdo_count; ++p) {
      Pdo& pdo = node.tpdo[static_cast<std::size_t>(p)];
      if (pdo.fresh) {
        pdo.fresh = false;
        pdo.missed = 0;
        any_fresh = true;
      } else if (synced) {
        ++pdo.missed;
        ++node.stats.late_tpdos;
        any_late = true;
        if (pdo.missed > config_.tpdo_timeout_cycles) {
          latch(CanFault::tpdo_missing, j,
                "node %d (joint A%d): TPDO%d (COB-ID 0x%03X) missing for %d SYNC cycles (limit %d)",
                int{node.id}, j + 1, pdo.number, unsigned{pdo.cob_id}, pdo.missed,
                config_.tpdo_timeout_cycles);
        }
      }
    }
    if (heartbeat_check && time - node.last_heartbeat > consumer) {
      latch(CanFault::heartbeat_lost, j,
            "node %d (joint A%d): heartbeat not seen for %lld ms (consumer time %d ms)",
            int{node.id}, j + 1,
            static_cast<long long>(
                std::chrono::duration_cast<std::chrono::milliseconds>(time - node.last_heartbeat)
                    .count()),
            config_.heartbeat_consumer_ms);
    }
    if (node.have_status) {
      const std::uint16_t sw = node.stats.statusword;
      if ((sw & cia402::sw::kFault) != 0) {
        latch(CanFault::drive_fault, j,
              "node %d (joint A%d): drive fault (statusword 0x%04X, state %s, last EMCY 0x%04X)",
              int{node.id}, j + 1, unsigned{sw}, cia402::to_string(node.stats.state),
              unsigned{node.stats.last_emcy_code});
      } else if (node.stats.state != cia402::State::operation_enabled) {
        latch(CanFault::drive_disabled, j,
              "node %d (joint A%d): left Operation enabled, now %s (statusword 0x%04X)",
              int{node.id}, j + 1, cia402::to_string(node.stats.state), unsigned{sw});
      }
    }
    state_.position_rad[j] = counts_to_position(node.scale, node.stats.position_counts);
    state_.velocity_rad_s[j] = counts_to_velocity(node.scale, node.stats.velocity_counts_s);
    state_.drive[static_cast<std::size_t>(j)] = drive_status(node.stats.state);
  }
  if (any_late) {
    ++stats_.late_cycles;
  }
  if (any_fresh) {
    state_.stamp = time;
  }
  return fault_ == CanFault::none ? hal::ReturnType::ok : hal::ReturnType::error;
}

void CanHardware::update_gripper() noexcept {
  // The drive bus has no gripper. A new open/close is accepted (done cleared) and, with the ideal
  // stand-in, finished at the next cycle; without it, finished at once.
  const hal::GripperAction action = gripper_command_.action;
  if (action == hal::GripperAction::hold) {
    gripper_state_.done = true;
    return;
  }
  if (options_.gripper == CanGripper::none) {
    gripper_action_ = action;
    gripper_state_.done = true;
    gripper_state_.holding = false;
    return;
  }
  if (action != gripper_action_) {
    gripper_action_ = action;
    gripper_state_.done = false;
    return;
  }
  gripper_state_.done = true;
  gripper_state_.holding = action == hal::GripperAction::close;
}

hal::ReturnType CanHardware::write(hal::Duration /*time*/, hal::Duration /*period*/) noexcept {
  if (!active_ || !bus_) {
    latch(CanFault::not_active, -1, "can: write before activate");
    return hal::ReturnType::error;
  }
  const bool bus_cycle = writes_in_cycle_ == 0;
  writes_in_cycle_ = (writes_in_cycle_ + 1) % bus_divider_;
  update_gripper();
  if (!bus_cycle) {
    return fault_ == CanFault::none ? hal::ReturnType::ok : hal::ReturnType::error;
  }
  for (Node& node : nodes_) {
    const int j = node.joint;
    std::int32_t target = node.stats.target_counts;
    std::int32_t velocity = 0;
    if (fault_ == CanFault::none) {
      std::int32_t counts = 0;
      if (position_to_counts(node.scale, command_.position_rad[j], counts) == UnitStatus::ok) {
        target = counts;
      } else {
        latch(CanFault::position_overflow, j,
              "node %d (joint A%d): commanded position does not fit the drive's int32 counts",
              int{node.id}, j + 1);
      }
      std::int32_t v = 0;
      if (velocity_to_counts(node.scale, command_.velocity_ff_rad_s[j], v) == UnitStatus::ok) {
        velocity = v;
      }
    }
    send_rpdos(node, cia402::cw::kEnableOperation, target, velocity);
  }
  (void)send_sync();
  return fault_ == CanFault::none ? hal::ReturnType::ok : hal::ReturnType::error;
}

}  // namespace kr210::can_backend
