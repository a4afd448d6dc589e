// CanHardware bring-up and teardown: socket, SDO configuration of every drive, NMT, the CiA 402
// enable and disable sequences (set-up thread; throws inside, returns hal::Status outside).
#include "can_internal.hpp"

#include "kr210/can_backend/busload.hpp"
#include "kr210/can_backend/error_names.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <thread>
#include <utility>

namespace kr210::can_backend {

namespace {
constexpr int kDisableCycles = 5;
constexpr std::uint16_t kObjSoftwareLimit = 0x607D;
constexpr std::uint16_t kObjFollowingErrorWindow = 0x6065;
constexpr std::uint16_t kObjFollowingErrorTimeout = 0x6066;
constexpr std::uint16_t kObjDigitalInputs = 0x60FD;
constexpr std::uint16_t kObjHomeOffset = 0x607C;
constexpr std::uint16_t kObjHomingMethod = 0x6098;
constexpr std::uint16_t kObjHomingSpeeds = 0x6099;
constexpr std::uint16_t kObjHomingAcceleration = 0x609A;
constexpr std::int8_t kModeHoming = 6;
constexpr std::uint16_t kCwHomingStart = 1u << 4;
constexpr std::uint16_t kSwHomingAttained = 1u << 12;
constexpr std::uint16_t kSwHomingError = 1u << 13;
/// The drive at a node id is not the one can.yaml expects: nothing may be written to it.
struct IdentityMismatch : std::runtime_error {
  using std::runtime_error::runtime_error;
};  // set-up cycles of "disable voltage" on a failure path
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

namespace {

// 0x6502 bits by name (CiA 402): what a drive says it supports, for the refusal message.
std::string mode_names(std::uint32_t modes) {
  static constexpr std::pair<int, const char*> kModes[] = {{0, "profile position (pp)"},
                                                           {1, "velocity (vl)"},
                                                           {2, "profile velocity (pv)"},
                                                           {3, "profile torque (tq)"},
                                                           {5, "homing (hm)"},
                                                           {6, "interpolated position (ip)"},
                                                           {7, "cyclic synchronous position (csp)"},
                                                           {8, "cyclic synchronous velocity (csv)"},
                                                           {9, "cyclic synchronous torque (cst)"}};
  std::string out;
  for (const auto& [bit, name] : kModes) {
    if ((modes & (1u << bit)) != 0) {
      out += (out.empty() ? "" : ", ") + std::string(name);
    }
  }
  if ((modes & 0xFFFF0000u) != 0) {
    out += (out.empty() ? "" : ", ") + std::string("vendor modes ") + hex(modes >> 16, 4);
  }
  return out.empty() ? "no mode at all" : out;
}

// The joint limits in counts, ordered (a direction of -1 swaps them).
std::pair<std::int64_t, std::int64_t> limit_counts(const JointScale& scale, double lower,
                                                   double upper) {
  auto counts = [&scale](double rad) {
    return std::round(static_cast<double>(scale.zero_offset_counts) +
                      static_cast<double>(scale.direction) * rad * scale.counts_per_rad);
  };
  const double a = counts(lower);
  const double b = counts(upper);
  const auto clamp = [](double v) {
    return static_cast<std::int64_t>(std::clamp(v, -2147483648.0, 2147483647.0));
  };
  return {clamp(std::min(a, b)), clamp(std::max(a, b))};
}

}  // namespace

void CanHardware::check_identity(Node& node) {
  // The first request tells a missing drive from a misconfigured one.
  (void)sdo_read(node, kObjDeviceType, 0);
  const config::CanIdentity& want = config_.nodes[static_cast<std::size_t>(node.joint)].identity;
  if (!want.any()) {
    return;
  }
  node.stats.vendor_id = sdo_read(node, 0x1018, 1);
  node.stats.product_code = sdo_read(node, 0x1018, 2);
  node.stats.revision = sdo_read(node, 0x1018, 3);
  node.stats.identity_read = true;
  const std::string found = "vendor id " + hex(node.stats.vendor_id, 8) + ", product code " +
                            hex(node.stats.product_code, 8) + ", revision " +
                            hex(node.stats.revision, 8);
  std::string expected;
  bool ok = true;
  if (want.vendor_id) {
    expected += "vendor id " + hex(*want.vendor_id, 8);
    ok = ok && node.stats.vendor_id == *want.vendor_id;
  }
  if (want.product_code) {
    expected +=
        (expected.empty() ? "" : ", ") + std::string("product code ") + hex(*want.product_code, 8);
    ok = ok && node.stats.product_code == *want.product_code;
  }
  if (want.revision_min || want.revision_max) {
    expected += (expected.empty() ? "" : ", ") + std::string("revision ") +
                hex(want.revision_min.value_or(0), 8) + ".." +
                hex(want.revision_max.value_or(0xFFFFFFFFu), 8);
    ok = ok && node.stats.revision >= want.revision_min.value_or(0) &&
         node.stats.revision <= want.revision_max.value_or(0xFFFFFFFFu);
  }
  if (!ok) {
    throw IdentityMismatch("can: " + node_name(node) + " is a different drive: found " + found +
                           ", can.yaml expects " + expected +
                           ". Nothing was written to it. Check the node id (a drive at the wrong "
                           "address) or update `identity:` in the bus configuration");
  }
}

void CanHardware::check_modes(Node& node) {
  const SdoMessage modes =
      sdo_transfer(node, canopen::sdo_read(node.id, cia402::kObjSupportedModes, 0));
  if (modes.kind == SdoKind::upload_response && (modes.value & kSupportsCsp) == 0) {
    throw std::runtime_error("can: " + node_name(node) +
                             " does not support cyclic synchronous position mode (csp, 0x6502 "
                             "bit 7), which kr210ctl drives it in: it supports " +
                             mode_names(modes.value) + " (0x6502 = " + hex(modes.value, 8) + ")");
  }
}

void CanHardware::write_setup_list(const Node& node, const std::vector<config::CanSdoWrite>& list) {
  for (const config::CanSdoWrite& w : list) {
    try {
      sdo_write(node, w.index, w.sub, config::sdo_size(w.type), w.raw());
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string(e.what()) + " (set-up list entry " +
                               object_name(w.index, w.sub) + " " + config::to_string(w.type) +
                               " = " + std::to_string(w.value) + ", line " +
                               std::to_string(w.line) + " of the bus configuration)");
    }
  }
}

void CanHardware::write_safety_layer(Node& node) {
  const auto j = static_cast<std::size_t>(node.joint);
  if (config_.software_position_limits && options_.have_joint_limits) {
    const double m = config_.software_limit_margin_rad;
    const auto [lo, hi] =
        limit_counts(node.scale, options_.joint_lower_rad[j] - m, options_.joint_upper_rad[j] + m);
    sdo_write(node, kObjSoftwareLimit, 1, 4, static_cast<std::uint32_t>(lo));
    sdo_write(node, kObjSoftwareLimit, 2, 4, static_cast<std::uint32_t>(hi));
  }
  if (config_.following_error_window_counts) {
    sdo_write(node, kObjFollowingErrorWindow, 0, 4, *config_.following_error_window_counts);
    sdo_write(node, kObjFollowingErrorTimeout, 0, 2,
              static_cast<std::uint32_t>(config_.following_error_timeout_ms));
  }
}

void CanHardware::configure_node(Node& node) {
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

  write_safety_layer(node);
  // The set-up lists last: a vendor object may depend on what the mapping set.
  write_setup_list(node, config_.sdo);
  write_setup_list(node, config_.nodes[static_cast<std::size_t>(node.joint)].sdo);
}

hal::Status CanHardware::configure() {
  clear_error();
  fault_ = CanFault::none;
  fault_joint_ = -1;
  configured_ = false;
  switched_on_ = false;
  std::array<bool, hal::kNumJoints> identified{};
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
    // Every drive is identified and its modes checked before anything is written to any: a
    // wrong drive at an address gets no write at all.
    for (Node& node : nodes_) {
      check_identity(node);
      identified[static_cast<std::size_t>(node.joint)] = true;
    }
    for (Node& node : nodes_) {
      check_modes(node);
    }
    for (Node& node : nodes_) {
      configure_node(node);
    }
  } catch (const std::exception& e) {
    const bool wrong_drive = dynamic_cast<const IdentityMismatch*>(&e) != nullptr;
    if (bus_) {
      // A drive left enabled by an earlier master (killed before its watchdog was configured)
      // must not stay so because this bring-up failed: disable voltage by SDO, one try each, to
      // the drives that are the ones configured (a different drive gets nothing).
      for (const Node& node : nodes_) {
        if (wrong_drive && !identified[static_cast<std::size_t>(node.joint)]) {
          continue;
        }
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
  const Sending sending(*this);
  drain(now);
  send_master_heartbeat_if_due();
  for (Node& node : nodes_) {
    std::uint16_t controlword = cia402::cw::kDisableVoltage;
    if (node.have_status) {
      controlword = node.machine.update(node.stats.statusword, now).controlword;
    }
    if (node.joint == homing_joint_ && homing_start_ &&
        controlword == cia402::cw::kEnableOperation) {
      controlword |= kCwHomingStart;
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

void CanHardware::engage_brakes_before_disable() {
  const int engage_ms = brake_delay_ms(false, true);
  const bool any_enabled = std::any_of(nodes_.begin(), nodes_.end(), [](const Node& n) {
    return n.stats.state == cia402::State::operation_enabled;
  });
  const bool was_released = brakes_released_;
  brakes_released_ = false;
  if (!was_released || !any_enabled || engage_ms <= 0) {
    return;
  }
  // The drives keep holding their position until the brakes have closed.
  for (Node& node : nodes_) {
    if (node.stats.state == cia402::State::operation_enabled) {
      node.machine.request(cia402::Target::enabled, hal::Duration{0});
    }
  }
  const auto t0 = Clock::now();
  (void)run_setup_cycles(
      [&](hal::Duration) { return Clock::now() - t0 >= std::chrono::milliseconds(engage_ms); },
      std::chrono::milliseconds(engage_ms + 1000));
}

std::string CanHardware::drive_all_to(cia402::Target target) {
  std::array<bool, hal::kNumJoints> reset_tried{};
  std::string failure;
  const auto reached_state = target == cia402::Target::enabled ? cia402::State::operation_enabled
                                                               : cia402::State::switched_on;
  for (Node& node : nodes_) {
    node.machine.request(target, hal::Duration{0});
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
              failure = "can: " + node_name(node) + " sent no TPDO within " +
                        std::to_string(options_.first_tpdo_timeout.count()) +
                        " ms after NMT start (" +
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
            node.machine.request(target, now);
            continue;
          }
          if (faulted && node.machine.target() == target) {
            if (!config_.fault_reset_at_startup) {
              failure = "can: " + node_name(node) + " is in fault at start-up (statusword " +
                        hex(node.stats.statusword, 4) + ", ";
              read_error_code_into(node, failure);
              failure +=
                  "); not resetting it: fault_reset_at_startup is false in the bus "
                  "configuration. Clear the cause, then reset the drive (kr210ctl drives "
                  "reset-fault) or allow the reset";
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
              (node.machine.target() == target && state != reached_state &&
               now > limit - std::chrono::seconds(1))) {
            const cia402::State stuck = node.machine.stuck_state() != cia402::State::unknown
                                            ? node.machine.stuck_state()
                                            : state;
            failure = "can: " + node_name(node) +
                      // "refuses to enable" also while switching on (the wording logs and
                      // tests look for), the state says how far it got.
                      " refuses to enable: CiA 402 transition timed out in state '" +
                      cia402::to_string(stuck) + "' (statusword " + hex(node.stats.statusword, 4) +
                      ", controlword sent " + hex(node.machine.last_controlword(), 4) +
                      ", timeout " + std::to_string(config_.transition_timeout_ms) + " ms)";
            if (stuck == cia402::State::switched_on && target == cia402::Target::enabled) {
              failure +=
                  ": a drive that switches on but does not enable often has Safe Torque Off "
                  "active (STO may be active; set sto_input_mask to see it in 0x60FD)";
            }
            return true;
          }
          if (state == reached_state && node.machine.target() == target) {
            ++reached;
          }
        }
        return reached == hal::kNumJoints;
      },
      limit);
  if (!ok && failure.empty()) {
    failure = std::string("can: the drives did not all reach ") + cia402::to_string(reached_state) +
              " in time";
  }
  return failure;
}

hal::Status CanHardware::switch_on() {
  if (!configured_ || !bus_) {
    return hal::Status::failure("can: switch on before a successful configure");
  }
  clear_error();
  fault_ = CanFault::none;
  fault_joint_ = -1;
  monitoring_ = false;
  switched_on_ = false;
  brakes_released_ = false;
  start_up_notes_.clear();
  next_master_heartbeat_ = Clock::now();
  std::string failure;
  try {
    for (Node& node : nodes_) {
      node.have_status = false;
      node.have_position = false;
      node.stats.state = cia402::State::unknown;
      node.stats.sto_active = false;
      for (Pdo& p : node.tpdo) {
        p.fresh = false;
        p.missed = 0;
      }
      send_nmt(NmtCommand::start, node.id);
    }
    failure = drive_all_to(cia402::Target::switched_on);
    if (failure.empty() && config_.sto_input_mask != 0) {
      for (Node& node : nodes_) {
        node.stats.digital_inputs = sdo_read(node, kObjDigitalInputs, 0);
        node.stats.sto_active = (node.stats.digital_inputs & config_.sto_input_mask) != 0;
      }
    }
    // Absolute-encoder joints (homing: none): the position must make sense with the configured
    // zero before anything moves; a lost position or a wrong zero_offset_counts shows here.
    for (const Node& node : nodes_) {
      const auto j = static_cast<std::size_t>(node.joint);
      if (!failure.empty() || !options_.have_joint_limits ||
          config_.nodes[j].homing.kind != config::CanHomingKind::none) {
        continue;
      }
      const double q = counts_to_position(node.scale, node.stats.position_counts);
      const double m = config_.software_limit_margin_rad;
      if (q < options_.joint_lower_rad[j] - m || q > options_.joint_upper_rad[j] + m) {
        char buf[400];
        std::snprintf(buf, sizeof(buf),
                      "can: %s reports %.4f rad (position actual %d counts, zero_offset_counts "
                      "%d), outside the joint limits [%.4f, %.4f] rad: with homing: none the "
                      "absolute position must fit the configured zero. Check zero_offset_counts "
                      "and direction, or configure homing for this joint",
                      node_name(node).c_str(), q, node.stats.position_counts,
                      node.scale.zero_offset_counts, options_.joint_lower_rad[j],
                      options_.joint_upper_rad[j]);
        failure = buf;
      }
    }
  } catch (const std::exception& e) {
    failure = e.what();
  }
  if (!failure.empty()) {
    disable_all_best_effort(kDisableCycles);
    return hal::Status::failure(failure);
  }
  for (const Node& node : nodes_) {
    if (node.stats.sto_active) {
      std::fprintf(stderr, "can: STO active on node %d (joint A%d; 0x60FD = 0x%08X)\n",
                   static_cast<int>(node.id), node.joint + 1, node.stats.digital_inputs);
    }
  }
  switched_on_ = true;
  return hal::Status::success();
}

hal::Status CanHardware::enable_operation() {
  if (!switched_on_ || !bus_) {
    return hal::Status::failure("can: enable before a successful switch on");
  }
  std::string failure;
  for (const Node& node : nodes_) {
    if (node.stats.sto_active) {
      failure += (failure.empty() ? "can: " : "; ") + std::string("STO active on node ") +
                 std::to_string(node.id) + " (joint A" + std::to_string(node.joint + 1) +
                 ", 0x60FD = " + hex(node.stats.digital_inputs, 8) + ")";
    }
  }
  if (!failure.empty()) {
    failure +=
        ": Safe Torque Off removes motor torque, so the drives cannot be enabled; every drive "
        "is configured and was switched on, and is now disabled. Release STO (the safety "
        "circuit), then enable";
  } else {
    try {
      failure = drive_all_to(cia402::Target::enabled);
      // Brakes open release_ms after the enable (drive-managed: by the drive itself;
      // master-managed: once the master clears 0x60FE, now); a setpoint before that would be
      // ignored or become a following error, so the first command waits (holding position).
      brakes_released_ = failure.empty();
      const int release_ms = brake_delay_ms(true, false);
      if (failure.empty() && release_ms > 0) {
        const auto t0 = Clock::now();
        (void)run_setup_cycles(
            [&](hal::Duration) {
              return Clock::now() - t0 >= std::chrono::milliseconds(release_ms);
            },
            std::chrono::milliseconds(release_ms + 1000));
      }
    } catch (const std::exception& e) {
      failure = e.what();
    }
  }
  if (!failure.empty()) {
    switched_on_ = false;
    // Leave the drives powerless rather than half enabled: disable voltage to every drive (the
    // ones that did enable follow it at the next SYNC), then NMT pre-operational.
    disable_all_best_effort(kDisableCycles);
    return hal::Status::failure(failure);
  }
  finish_activation();
  return hal::Status::success();
}

hal::Status CanHardware::activate() {
  if (!configured_ || !bus_) {
    return hal::Status::failure("can: activate before a successful configure");
  }
  if (hal::Status s = switch_on(); !s.ok) {
    return s;
  }
  if (hal::Status s = enable_operation(); !s.ok) {
    return s;
  }
  for (const Node& node : nodes_) {
    const config::CanHoming& h = config_.nodes[static_cast<std::size_t>(node.joint)].homing;
    if (h.kind == config::CanHomingKind::cia402 && h.on_start_up) {
      if (hal::Status s = home(node.joint, h); !s.ok) {
        return s;
      }
    }
  }
  return hal::Status::success();
}

void CanHardware::finish_activation() {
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
  hold_state_ = hal::HoldState::released;
  hold_phase_ = HoldPhase::none;
  hold_wanted_ = false;
  first_read_ = true;
  monitoring_ = true;
  if (!start_up_notes_.empty()) {
    // Set-up thread: a fault reset is something the operator must see (logs go to stderr).
    std::fprintf(stderr, "can: warning: %s\n", start_up_notes_.c_str());
  }
  active_since_ = Clock::now();
  active_ = true;
  start_heartbeat_bridge();
}

hal::Status CanHardware::home(int joint, const config::CanHoming& homing) {
  if (!active_ || !bus_ || joint < 0 || joint >= hal::kNumJoints) {
    return hal::Status::failure("can: home needs the drives enabled (after enable_operation)");
  }
  // The set-up cycles below send the master's heartbeat themselves.
  stop_heartbeat_bridge();
  monitoring_ = false;
  Node& node = nodes_[static_cast<std::size_t>(joint)];
  std::string failure;
  char what[200];
  std::snprintf(what, sizeof(what), "homing of %s with method %d", node_name(node).c_str(),
                homing.method);
  try {
    sdo_write(node, kObjHomingMethod, 0, 1,
              static_cast<std::uint32_t>(static_cast<std::uint8_t>(homing.method)));
    sdo_write(node, kObjHomeOffset, 0, 4, static_cast<std::uint32_t>(homing.offset_counts));
    if (homing.method != 35 && homing.method != 37) {
      sdo_write(node, kObjHomingSpeeds, 1, 4, homing.speed_switch);
      sdo_write(node, kObjHomingSpeeds, 2, 4, homing.speed_zero);
      sdo_write(node, kObjHomingAcceleration, 0, 4, homing.acceleration);
    }
    sdo_write(node, cia402::kObjModesOfOperation, 0, 1,
              static_cast<std::uint32_t>(static_cast<std::uint8_t>(kModeHoming)));
    homing_joint_ = joint;
    homing_start_ = false;
    int cycles = 0;
    std::uint16_t sw = 0;
    const bool done = run_setup_cycles(
        [&](hal::Duration) {
          // Bit 4 goes high one cycle after the mode change was seen with it low: the start is
          // its 0 -> 1 edge.
          homing_start_ = ++cycles > 2;
          sw = node.stats.statusword;
          if (node.machine.state() != cia402::State::operation_enabled) {
            failure = std::string("can: ") + what +
                      " failed: the drive left Operation enabled "
                      "(state '" +
                      cia402::to_string(node.machine.state()) + "', statusword " + hex(sw, 4) + ")";
            return true;
          }
          if (!homing_start_ || cycles < 5) {
            return false;
          }
          if ((sw & kSwHomingError) != 0) {
            failure = std::string("can: ") + what +
                      " failed: the drive reports a homing error "
                      "(statusword " +
                      hex(sw, 4) + ", bit 13)";
            return true;
          }
          return (sw & kSwHomingAttained) != 0 && (sw & cia402::sw::kTargetReached) != 0;
        },
        std::chrono::milliseconds(homing.timeout_ms));
    homing_start_ = false;
    if (!done && failure.empty()) {
      failure = std::string("can: ") + what + " timed out after " +
                std::to_string(homing.timeout_ms) + " ms (statusword " + hex(sw, 4) +
                ": homing attained (bit 12) " +
                ((sw & kSwHomingAttained) != 0 ? "set" : "not set") + ", target reached (bit 10) " +
                ((sw & cia402::sw::kTargetReached) != 0 ? "set" : "not set") + ")";
    }
    // Bit 4 low again for a few cycles, then CSP.
    (void)run_setup_cycles([&, n = 0](hal::Duration) mutable { return ++n >= 3; },
                           std::chrono::milliseconds(500));
    homing_joint_ = -1;
    if (failure.empty()) {
      sdo_write(node, cia402::kObjModesOfOperation, 0, 1, kModeCsp);
    }
  } catch (const std::exception& e) {
    failure = e.what();
  }
  homing_joint_ = -1;
  homing_start_ = false;
  if (!failure.empty()) {
    active_ = false;
    switched_on_ = false;
    disable_all_best_effort(kDisableCycles);
    return hal::Status::failure(failure);
  }
  // The position counter was re-zeroed: the command starts at the new measured position.
  finish_activation();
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
  switched_on_ = false;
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
    // Master-managed brakes close first, while the drives still hold position.
    engage_brakes_before_disable();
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
  brakes_released_ = false;  // the brake outputs go engaged with the disable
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

void CanHardware::open() {
  if (!bus_) {
    open_socket();
  }
}

std::uint32_t CanHardware::read_object(int joint, std::uint16_t index, std::uint8_t sub) {
  open();
  return sdo_read(nodes_.at(static_cast<std::size_t>(joint)), index, sub);
}

void CanHardware::write_object(int joint, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                               std::uint32_t value, bool check_readback) {
  open();
  sdo_write(nodes_.at(static_cast<std::size_t>(joint)), index, sub, size, value, check_readback);
}

void CanHardware::nmt(NmtCommand command, canopen::NodeId node) {
  open();
  send_nmt(command, node);
}

hal::Status CanHardware::shutdown() {
  hal::Status status = hal::Status::success();
  if (active_ || switched_on_) {
    status = deactivate();
  }
  bus_.reset();
  configured_ = false;
  return status;
}

}  // namespace kr210::can_backend
