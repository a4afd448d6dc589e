// CanHardware bring-up and teardown: socket, SDO configuration of every drive, NMT, the CiA 402
// enable and disable sequences (set-up thread; throws inside, returns hal::Status outside).
#include "can_internal.hpp"

#include "kr210/can_backend/busload.hpp"
#include "kr210/can_backend/error_names.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <thread>
#include <utility>

namespace kr210::can_backend {

namespace {
constexpr int kDisableCycles = 5;  // set-up cycles of "disable voltage" on a failure path
using canopen::CobClass;
using canopen::NmtCommand;
using canopen::NmtState;
using canopen::SdoKind;
using canopen::SdoMessage;
using detail::Clock;
using namespace detail;  // NOLINT: the helpers of can_internal.hpp
}  // namespace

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

  // The drive's watchdog of the master: a master that dies (kill -9, a crash, a hang) stops
  // sending its heartbeat from the control loop, and the drive stops itself per 0x6007.
  sdo_write(node, cia402::kObjQuickStopOption, 0, 2,
            static_cast<std::uint32_t>(static_cast<std::uint16_t>(config_.quick_stop_option)));
  sdo_write(
      node, cia402::kObjAbortConnectionOption, 0, 2,
      static_cast<std::uint32_t>(static_cast<std::uint16_t>(config_.abort_connection_option)));
  const std::uint32_t consumer =
      config_.master_heartbeat_ms > 0 && config_.drive_heartbeat_consumer_ms > 0
          ? (static_cast<std::uint32_t>(config_.master_node_id) << 16) |
                static_cast<std::uint32_t>(config_.drive_heartbeat_consumer_ms)
          : 0u;
  sdo_write(node, kObjHeartbeatConsumer, 1, 4, consumer);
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
    if (bus_) {
      // A drive left enabled by an earlier master (killed before its watchdog was configured)
      // must not stay so because this bring-up failed: disable voltage by SDO, one try each.
      for (const Node& node : nodes_) {
        Frame f;
        if (canopen::encode_sdo_request(canopen::sdo_write(node.id, cia402::kObjControlword, 0, 2,
                                                           cia402::cw::kDisableVoltage),
                                        f) == canopen::Status::ok) {
          (void)bus_->send(f);
        }
      }
    }
    return hal::Status::failure(e.what());
  }
  configured_ = true;
  return hal::Status::success();
}

void CanHardware::setup_cycle(hal::Duration now, bool /*enabling*/) {
  drain(now);
  send_master_heartbeat_if_due();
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
  start_up_notes_.clear();
  next_master_heartbeat_ = Clock::now();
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
              if (!config_.fault_reset_at_startup) {
                failure = "can: " + node_name(node) + " is in fault at start-up (statusword " +
                          hex(node.stats.statusword, 4) + ", ";
                read_error_code_into(node, failure);
                failure +=
                    "); not resetting it: fault_reset_at_startup is false in the bus "
                    "configuration. Clear the cause, then reset the drive or allow the reset";
                return true;
              }
              if (reset_tried[j]) {
                failure = "can: " + node_name(node) +
                          " is in fault and stays there after a fault "
                          "reset (statusword " +
                          hex(node.stats.statusword, 4) + ", last EMCY " +
                          names::describe_emcy(node.stats.last_emcy_code) + ")";
                return true;
              }
              reset_tried[j] = true;
              std::string note = node_name(node) + " was in fault at start-up (";
              read_error_code_into(node, note);
              start_up_notes_ += (start_up_notes_.empty() ? "" : "; ") + note +
                                 "): fault reset (fault_reset_at_startup: true)";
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
    // Leave the drives powerless rather than half enabled: disable voltage to every drive (the
    // ones that did enable follow it at the next SYNC), then NMT pre-operational.
    disable_all_best_effort(kDisableCycles);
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
  if (!start_up_notes_.empty()) {
    // Set-up thread: a fault reset is something the operator must see (logs go to stderr).
    std::fprintf(stderr, "can: warning: %s\n", start_up_notes_.c_str());
  }
  active_since_ = Clock::now();
  active_ = true;
  start_heartbeat_bridge();
  return hal::Status::success();
}

void CanHardware::start_heartbeat_bridge() {
  stop_heartbeat_bridge();
  if (config_.master_heartbeat_ms <= 0) {
    return;
  }
  cycle_started_.store(false);
  const auto period = std::chrono::milliseconds(config_.master_heartbeat_ms);
  Frame f;
  if (canopen::encode_heartbeat(static_cast<canopen::NodeId>(config_.master_node_id),
                                NmtState::operational, f) != canopen::Status::ok) {
    return;
  }
  heartbeat_bridge_ = std::thread([this, period, f] {
    // Only the socket's send (thread safe) is shared with the control thread.
    auto next = Clock::now();
    while (!cycle_started_.load(std::memory_order_acquire)) {
      if (Clock::now() >= next) {
        (void)bus_->send(f);
        next += period;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
}

void CanHardware::stop_heartbeat_bridge() noexcept {
  cycle_started_.store(true, std::memory_order_release);
  if (heartbeat_bridge_.joinable()) {
    heartbeat_bridge_.join();
  }
}

hal::Status CanHardware::deactivate() {
  stop_heartbeat_bridge();
  monitoring_ = false;
  active_ = false;
  if (!bus_) {
    return hal::Status::success();
  }
  // A drive that has sent nothing for the master's heartbeat consumer time is gone (killed, cut
  // off, powered down): waiting for it would only delay the report of the fault that named it.
  // Its own watchdog (0x1016 / 0x6007) has stopped it.
  const auto silent_after = std::chrono::milliseconds(std::max(config_.heartbeat_consumer_ms, 50));
  auto silent = [&](const Node& node) { return Clock::now() - node.last_rx > silent_after; };
  std::string failure;
  try {
    for (Node& node : nodes_) {
      node.machine.request(cia402::Target::disabled, hal::Duration{0});
    }
    const bool ok = run_setup_cycles(
        [&](hal::Duration) {
          for (const Node& node : nodes_) {
            if (silent(node)) {
              continue;
            }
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
        if (!silent(node) && node.machine.state() != cia402::State::switch_on_disabled) {
          // Appended piece by piece: GCC 12 at -O3 reports a false -Wrestrict (GCC PR 105329)
          // for `" " + std::string&&` inlined here.
          failure += ' ';
          failure += node_name(node);
          failure += " in '";
          failure += cia402::to_string(node.machine.state());
          failure += '\'';
        }
      }
    }
    send_nmt(NmtCommand::enter_pre_operational, 0);
  } catch (const std::exception& e) {
    failure = e.what();
  }
  return failure.empty() ? hal::Status::success() : hal::Status::failure(failure);
}

void CanHardware::disable_all_best_effort(int cycles) noexcept {
  if (!bus_) {
    return;
  }
  monitoring_ = false;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / config_.rate_hz));
  auto next = Clock::now();
  for (int c = 0; c < cycles; ++c) {
    const auto now = std::chrono::duration_cast<hal::Duration>(Clock::now().time_since_epoch());
    drain(now);
    send_master_heartbeat_if_due();
    for (Node& node : nodes_) {
      send_rpdos(node, cia402::cw::kDisableVoltage, node.stats.position_counts, 0);
    }
    (void)send_sync();
    next += period;
    std::this_thread::sleep_until(next);
  }
  Frame f;
  if (canopen::encode_nmt(NmtCommand::enter_pre_operational, 0, f) == canopen::Status::ok) {
    (void)bus_->send(f);
  }
}

void CanHardware::read_error_code_into(Node& node, std::string& text) {
  if (node.stats.last_emcy_code != 0) {
    text += "EMCY " + names::describe_emcy(node.stats.last_emcy_code);
    return;
  }
  try {
    const std::uint32_t code = sdo_read(node, cia402::kObjErrorCode, 0) & 0xFFFFu;
    node.stats.last_emcy_code = static_cast<std::uint16_t>(code);
    text += "no EMCY seen, error code 0x603F = " +
            names::describe_emcy(static_cast<std::uint16_t>(code));
  } catch (const std::exception& e) {
    text += std::string("no EMCY seen, error code unreadable: ") + e.what();
  }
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

}  // namespace kr210::can_backend
