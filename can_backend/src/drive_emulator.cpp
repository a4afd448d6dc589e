// One emulated CiA 402 drive: set-up, NMT slave, heartbeat, SYNC-driven PDOs, the master's
// watchdog, fault injection, frames in and out. Sans-I/O: frames in, frames out, time passed in.
// The CiA 402 state machine and axis are in emulator_cia402.cpp, the SDO server in
// emulator_sdo.cpp.
#include "emulator_internal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace kr210::can_backend {
namespace {
using canopen::NmtState;
using canopen::SdoAbort;
using cia402::State;
using namespace emulator_detail;  // NOLINT: the emulator's shared helpers
}  // namespace

// ---- Outbox ------------------------------------------------------------------------------------

bool DriveEmulator::Outbox::push(const Frame& f, std::uint64_t release,
                                 Duration release_at) noexcept {
  if (size_ == kOutboxCapacity) {
    return false;
  }
  items_[(head_ + size_) % kOutboxCapacity] = Pending{f, release, release_at};
  ++size_;
  return true;
}

bool DriveEmulator::Outbox::front_ready(std::uint64_t syncs, Duration now) const noexcept {
  if (size_ == 0) {
    return false;
  }
  const Pending& p = items_[head_];
  return p.release_sync <= syncs || (p.release_at.count() > 0 && now >= p.release_at);
}

void DriveEmulator::Outbox::pop() noexcept {
  head_ = (head_ + 1) % kOutboxCapacity;
  --size_;
}

// ---- Set-up ------------------------------------------------------------------------------------

DriveEmulatorConfig emulator_config(const config::CanConfig& config, int joint) {
  if (joint < 1 || joint > config::kCanJoints) {
    throw std::invalid_argument("emulator_config: joint " + std::to_string(joint) + " is not 1..6");
  }
  const config::CanNodeConfig& node = config.nodes[static_cast<std::size_t>(joint - 1)];
  DriveEmulatorConfig out;
  out.node = static_cast<canopen::NodeId>(node.node_id);
  out.heartbeat_ms = static_cast<std::uint16_t>(config.heartbeat_producer_ms);
  out.fd = config.fd;
  // The emulated axis is as fast as a typical servo motor (6000 rpm) through its encoder, so the
  // joint can move at the robot's own speed limits (J1 at gear 160: 3.9 rad/s > 2.15 rad/s).
  constexpr double kMotorMaxRevPerS = 6000.0 / 60.0;
  out.axis.max_velocity_counts_s =
      kMotorMaxRevPerS * static_cast<double>(node.counts_per_motor_turn);
  auto convert = [](const std::vector<config::CanPdoConfig>& in, std::array<EmulatedPdo, 4>& pdos,
                    std::uint8_t& count) {
    count = 0;
    for (const config::CanPdoConfig& p : in) {
      if (p.entries.size() > 8) {
        throw std::invalid_argument("PDO " + std::to_string(p.number) + " maps " +
                                    std::to_string(p.entries.size()) +
                                    " objects; the emulated drive supports 8 per PDO");
      }
      EmulatedPdo e;
      e.number = static_cast<std::uint8_t>(p.number);
      e.transmission_type = static_cast<std::uint8_t>(p.transmission_type);
      for (const config::CanPdoEntry& entry : p.entries) {
        (void)e.mapping.add(entry.index, entry.sub, entry.bits);
      }
      pdos[count++] = e;
    }
  };
  out.commissioning.drive_brake = node.brake.mode == config::CanBrakeMode::drive;
  out.commissioning.brake_release_ms = node.brake.release_ms;
  out.commissioning.master_brake = node.brake.mode == config::CanBrakeMode::master;
  out.commissioning.brake_engage_ms = node.brake.engage_ms;
  convert(config.rpdo, out.rpdo, out.rpdo_count);
  convert(config.tpdo, out.tpdo, out.tpdo_count);
  return out;
}

DriveEmulator::DriveEmulator(const DriveEmulatorConfig& config)
    : config_(config), rng_(config.faults.seed) {
  if (config.node < 1 || config.node > canopen::kMaxNodeId) {
    throw std::invalid_argument("drive emulator: node id " + std::to_string(config.node) +
                                " is not 1..127");
  }
  if (!(config.faults.drop_probability >= 0.0 && config.faults.drop_probability <= 1.0) ||
      !(config.faults.corrupt_probability >= 0.0 && config.faults.corrupt_probability <= 1.0)) {
    throw std::invalid_argument("drive emulator: drop and corrupt probabilities must be in [0, 1]");
  }
  od::DriveObjects objects;
  objects.node = config.node;
  objects.heartbeat_ms = config.heartbeat_ms;
  const DriveIdentity& id = config.identity;
  objects.vendor_id = id.vendor_id;
  objects.product_code = id.product_code;
  objects.revision = id.revision;
  objects.serial = id.serial != 0 ? id.serial : 0x20260000u + config.node;
  objects.device_name = id.device_name;
  objects.hardware_version = id.hardware_version;
  objects.software_version = id.software_version;
  objects.supported_modes = id.supported_modes;
  od_ = od::make_drive_dictionary(objects);
  add_commissioning_objects();
  configure_pdos_from(config);
  initial_od_ = od_;
  position_ = config.axis.initial_position_counts;
  target_ = position_;
  reload_pdos();
  update_objects();
}

void DriveEmulator::configure_pdos_from(const DriveEmulatorConfig& config) {
  const std::size_t max_bits = config.fd ? 8 * kFdMaxLen : 8 * kClassicMaxLen;
  auto apply = [&](const EmulatedPdo& p, bool transmit) {
    if (p.number < 1 || p.number > 4) {
      throw std::invalid_argument("drive emulator: PDO number " + std::to_string(p.number) +
                                  " is not 1..4");
    }
    if (p.transmission_type < 1 || p.transmission_type > 240) {
      throw std::invalid_argument("drive emulator: PDO " + std::to_string(p.number) +
                                  ": only synchronous transmission types 1..240 are emulated");
    }
    const auto n = static_cast<std::uint16_t>(p.number - 1);
    const auto comm = static_cast<std::uint16_t>((transmit ? 0x1800 : 0x1400) + n);
    const auto map = static_cast<std::uint16_t>((transmit ? 0x1A00 : 0x1600) + n);
    (void)od_.set(map, 0, 0);
    std::uint8_t sub = 1;
    for (const canopen::PdoEntry& e : p.mapping.view()) {
      (void)od_.set(map, sub++, od::mapping_value(e.index, e.sub, e.bits));
    }
    const SdoAbort check = od::check_mapping(od_, map, p.mapping.count, transmit, max_bits);
    if (check != SdoAbort::none) {
      throw std::invalid_argument(
          "drive emulator: the mapping of " + std::string(transmit ? "TPDO" : "RPDO") +
          std::to_string(p.number) + " is not valid for a CiA 402 drive (abort code " +
          std::to_string(static_cast<std::uint32_t>(check)) + ")");
    }
    (void)od_.set(map, 0, p.mapping.count);
    (void)od_.set(comm, 2, p.transmission_type);
    const std::uint32_t cob = transmit ? canopen::cob_tpdo(p.number, config.node)
                                       : canopen::cob_rpdo(p.number, config.node);
    (void)od_.set(comm, 1, cob);
  };
  for (std::uint8_t i = 0; i < config.rpdo_count; ++i) {
    apply(config.rpdo[i], false);
  }
  for (std::uint8_t i = 0; i < config.tpdo_count; ++i) {
    apply(config.tpdo[i], true);
  }
}

// ---- NMT, boot, heartbeat ----------------------------------------------------------------------

void DriveEmulator::boot(Duration now) noexcept {
  booted_ = true;
  nmt_ = NmtState::pre_operational;
  if (state_ == State::not_ready_to_switch_on) {
    enter_state(State::switch_on_disabled);  // T1: self test done
  }
  Frame f;
  if (canopen::encode_heartbeat(config_.node, NmtState::boot_up, f) == canopen::Status::ok) {
    send_now(f);
  }
  next_heartbeat_ = now + std::chrono::milliseconds(od_.get(0x1017, 0));
}

void DriveEmulator::reset_communication() noexcept {
  // Restore 0x1000..0x1FFF (the communication profile area) to its power-on values.
  (void)od_.set(0x1017, 0, initial_od_.get(0x1017, 0));
  (void)od_.set(0x1016, 1, initial_od_.get(0x1016, 1));
  watchdog_armed_ = false;
  watchdog_tripped_ = false;
  for (std::uint16_t n = 0; n < 4; ++n) {
    for (const std::uint16_t base : {std::uint16_t{0x1400}, std::uint16_t{0x1800}}) {
      for (std::uint8_t sub = 1; sub <= 2; ++sub) {
        (void)od_.set(static_cast<std::uint16_t>(base + n), sub,
                      initial_od_.get(static_cast<std::uint16_t>(base + n), sub));
      }
    }
    for (const std::uint16_t base : {std::uint16_t{0x1600}, std::uint16_t{0x1A00}}) {
      for (std::uint8_t sub = 0; sub <= 8; ++sub) {
        (void)od_.set(static_cast<std::uint16_t>(base + n), sub,
                      initial_od_.get(static_cast<std::uint16_t>(base + n), sub));
      }
    }
  }
  now_box_.clear();
  delayed_box_.clear();
  delayed_sdo_box_.clear();
  reload_pdos();
}

void DriveEmulator::reload_pdos() noexcept {
  for (std::uint16_t n = 0; n < 4; ++n) {
    auto load = [&](ActivePdo& pdo, std::uint16_t comm, std::uint16_t map) {
      const std::uint32_t cob = od_.get(comm, 1, kCobInvalid);
      pdo.mapping = od::read_mapping(od_, map);
      pdo.valid = (cob & kCobInvalid) == 0 && pdo.mapping.count > 0;
      pdo.cob_id = cob & kStdIdMask;
      pdo.transmission_type = static_cast<std::uint8_t>(od_.get(comm, 2, 1));
    };
    load(rpdos_[n], static_cast<std::uint16_t>(0x1400 + n), static_cast<std::uint16_t>(0x1600 + n));
    load(tpdos_[n], static_cast<std::uint16_t>(0x1800 + n), static_cast<std::uint16_t>(0x1A00 + n));
    rpdo_has_pending_[n] = false;
  }
}

void DriveEmulator::handle_nmt(const Frame& frame, Duration now) noexcept {
  canopen::NmtMessage m;
  if (canopen::decode_nmt(frame, m) != canopen::Status::ok) {
    return;
  }
  if (m.node != 0 && m.node != config_.node) {
    return;
  }
  switch (m.command) {
    case canopen::NmtCommand::start:
      nmt_ = NmtState::operational;
      break;
    case canopen::NmtCommand::stop:
      nmt_ = NmtState::stopped;
      break;
    case canopen::NmtCommand::enter_pre_operational:
      nmt_ = NmtState::pre_operational;
      break;
    case canopen::NmtCommand::reset_node:
      // Application reset: every object back to power-on values, power stage off.
      od_ = initial_od_;
      now_box_.clear();
      delayed_box_.clear();
      delayed_sdo_box_.clear();
      reload_pdos();
      last_controlword_ = 0;
      state_ = State::not_ready_to_switch_on;
      velocity_ = 0.0;
      target_ = position_;
      boot(now);
      update_objects();
      break;
    case canopen::NmtCommand::reset_communication:
      reset_communication();
      boot(now);
      break;
  }
}

// ---- SYNC and PDOs -----------------------------------------------------------------------------

void DriveEmulator::handle_sync(Duration now) noexcept {
  ++counters_.syncs;
  const double dt_s =
      last_sync_ ? std::min(std::chrono::duration<double>(now - *last_sync_).count(), 0.1) : 0.0;
  last_sync_ = now;
  const bool operational = nmt_ == NmtState::operational;

  if (operational) {
    // Synchronous RPDOs take effect at the SYNC after they were received.
    for (std::size_t n = 0; n < rpdos_.size(); ++n) {
      if (!rpdo_has_pending_[n]) {
        continue;
      }
      rpdo_has_pending_[n] = false;
      const bool was_enabled = state_ == State::operation_enabled;
      const canopen::PdoMapping& map = rpdos_[n].mapping;
      for (std::uint8_t i = 0; i < map.count; ++i) {
        const canopen::PdoEntry& e = map.entries[i];
        const std::uint64_t raw = rpdo_pending_[n][i];
        if (e.index == cia402::kObjControlword && e.sub == 0) {
          apply_controlword(static_cast<std::uint16_t>(raw));
        } else if (e.index == cia402::kObjTargetPosition && e.sub == 0) {
          (void)od_.set(e.index, e.sub, static_cast<std::uint32_t>(raw));
          // A target sent with the enabling controlword is ignored: the drive holds on enable.
          if (was_enabled && state_ == State::operation_enabled) {
            target_ = static_cast<double>(canopen::sign_extend(raw, 32));
          }
        } else {
          (void)od_.set(e.index, e.sub, static_cast<std::uint32_t>(raw));
        }
      }
    }
  }

  step_axis(dt_s);
  update_objects();

  if (!operational) {
    return;
  }
  for (const ActivePdo& pdo : tpdos_) {
    if (!pdo.valid || pdo.transmission_type < 1 || pdo.transmission_type > 240 ||
        counters_.syncs % pdo.transmission_type != 0) {
      continue;
    }
    canopen::PdoValues values{};
    for (std::uint8_t i = 0; i < pdo.mapping.count; ++i) {
      values[i] = od_.get(pdo.mapping.entries[i].index, pdo.mapping.entries[i].sub);
    }
    Frame f;
    if (canopen::encode_pdo(pdo.cob_id, pdo.mapping, values, config_.fd, f) ==
        canopen::Status::ok) {
      send_delayed(f);
    }
  }
}

void DriveEmulator::handle_rpdo(const Frame& frame, int pdo) noexcept {
  const auto n = static_cast<std::size_t>(pdo);
  canopen::PdoValues values{};
  const canopen::Status st =
      canopen::decode_pdo(frame, rpdos_[n].cob_id, rpdos_[n].mapping, values);
  if (st == canopen::Status::wrong_length) {
    ++counters_.rpdo_errors;
    send_emcy(kEmcyRpdoLength,
              static_cast<std::uint8_t>(od_.get(0x1001, 0) | error_register_for(kEmcyRpdoLength)));
    return;
  }
  if (st == canopen::Status::ok) {
    rpdo_pending_[n] = values;
    rpdo_has_pending_[n] = true;
  }
}

// ---- Frames in, frames out ---------------------------------------------------------------------

void DriveEmulator::send_now(const Frame& f) noexcept {
  if (!now_box_.push(f, 0)) {
    ++counters_.outbox_overflow;
  }
}

void DriveEmulator::send_delayed(const Frame& f) noexcept {
  if (!delayed_box_.push(f, counters_.syncs + config_.faults.delay_cycles)) {
    ++counters_.outbox_overflow;
  }
}

void DriveEmulator::send_sdo_response(const Frame& f, Duration now) noexcept {
  // Late by delay_cycles SYNCs or as many interpolation periods, whichever comes first: an SDO
  // configuration runs before any SYNC, and must still be answered.
  const std::uint32_t value = od_.get(cia402::kObjInterpolationPeriod, 1);
  const auto exponent = static_cast<std::int8_t>(od_.get(cia402::kObjInterpolationPeriod, 2));
  const double period_s = static_cast<double>(value == 0 ? 4 : value) *
                          std::pow(10.0, exponent < -9 || exponent > 0 ? -3 : exponent);
  const auto delay = std::chrono::duration_cast<Duration>(
      std::chrono::duration<double>(period_s * static_cast<double>(config_.faults.delay_cycles)));
  const Duration at = config_.faults.delay_cycles == 0 ? Duration{0} : now + delay;
  if (!delayed_sdo_box_.push(f, counters_.syncs + config_.faults.delay_cycles,
                             at.count() == 0 ? Duration{0} : at)) {
    ++counters_.outbox_overflow;
  }
}

void DriveEmulator::check_watchdog(Duration now) noexcept {
  const std::uint32_t entry = od_.get(0x1016, 1);
  const auto timeout = std::chrono::milliseconds(entry & 0xFFFFu);
  if (!watchdog_armed_ || timeout.count() == 0 || watchdog_tripped_ ||
      now - master_heartbeat_at_ <= timeout || nmt_ != NmtState::operational) {
    return;
  }
  watchdog_tripped_ = true;
  ++counters_.watchdog_trips;
  const auto reg =
      static_cast<std::uint8_t>(od_.get(0x1001, 0) | kErrRegGeneric | kErrRegCommunication);
  (void)od_.set(0x1001, 0, reg);
  send_emcy(cia402::kEmcyHeartbeatLost, reg);
  const auto option = static_cast<std::int16_t>(od_.get(cia402::kObjAbortConnectionOption, 0));
  switch (option) {
    case 1:  // fault signal
      if (state_ != State::fault && state_ != State::fault_reaction_active) {
        (void)od_.set(cia402::kObjErrorCode, 0, cia402::kEmcyHeartbeatLost);
        enter_state(State::fault_reaction_active);
      }
      break;
    case 2:  // disable voltage
      apply_controlword(cia402::cw::kDisableVoltage);
      break;
    case 3:  // quick stop: T11 from Operation enabled, T7/T10 to Switch on disabled otherwise
      apply_controlword(cia402::cw::kQuickStop);
      break;
    default:
      break;
  }
}

void DriveEmulator::record_error(std::uint16_t code) noexcept {
  // 0x1003: the newest at sub 1, the others move down, the oldest falls off.
  for (std::uint8_t sub = od::kErrorHistory; sub > 1; --sub) {
    (void)od_.set(0x1003, sub, od_.get(0x1003, static_cast<std::uint8_t>(sub - 1)));
  }
  (void)od_.set(0x1003, 1, code);
  const std::uint32_t count = od_.get(0x1003, 0);
  (void)od_.set(0x1003, 0, count < od::kErrorHistory ? count + 1 : count);
}

void DriveEmulator::send_emcy(std::uint16_t code, std::uint8_t error_register) noexcept {
  if (code != kEmcyErrorReset) {
    record_error(code);
  }
  canopen::Emcy e;
  e.node = config_.node;
  e.error_code = code;
  e.error_register = error_register;
  Frame f;
  if (canopen::encode_emcy(e, f) == canopen::Status::ok) {
    send_now(f);
  }
}

void DriveEmulator::on_frame(const Frame& frame, Duration now) noexcept {
  ++counters_.received;
  if (!booted_) {
    boot(now);
  }
  if (!is_valid(frame) || is_rtr(frame) || is_extended(frame)) {
    return;
  }
  if (frame.id == canopen::kCobNmt) {
    handle_nmt(frame, now);
    return;
  }
  if (const std::uint32_t entry = od_.get(0x1016, 1);
      (entry & 0xFFFFu) != 0 &&
      frame.id == canopen::cob_heartbeat(static_cast<canopen::NodeId>((entry >> 16) & 0x7F))) {
    watchdog_armed_ = true;
    watchdog_tripped_ = false;
    master_heartbeat_at_ = now;
    return;
  }
  if (nmt_ == NmtState::stopped) {
    return;  // only NMT is served in stopped
  }
  if (frame.id == canopen::kCobSync) {
    std::uint8_t counter = 0;
    if (canopen::decode_sync(frame, counter) == canopen::Status::ok) {
      handle_sync(now);
    }
    return;
  }
  if (frame.id == canopen::cob_sdo_rx(config_.node)) {
    handle_sdo(frame, now);
    return;
  }
  if (nmt_ == NmtState::operational) {
    for (std::size_t n = 0; n < rpdos_.size(); ++n) {
      if (rpdos_[n].valid && rpdos_[n].cob_id == frame.id) {
        handle_rpdo(frame, static_cast<int>(n));
        return;
      }
    }
  }
}

std::size_t DriveEmulator::poll(Duration now, std::span<Frame> out) noexcept {
  if (!booted_) {
    boot(now);
  }
  now_ = now;
  if (state_ == State::fault_reaction_active) {
    enter_state(State::fault);  // T14: the fault reaction (stop) is done
  }
  if (state_ == State::quick_stop_active) {
    // The axis model stops at once (no SYNC moves it in this state); options 0..2 then leave
    // for Switch on disabled (T12), 5 and 6 stay in Quick stop active.
    const auto option = static_cast<std::int16_t>(od_.get(cia402::kObjQuickStopOption, 0));
    if (option >= 0 && option <= 2) {
      enter_state(State::switch_on_disabled);
    }
  }
  if (config_.faults.fault_at && !fault_fired_ && now >= *config_.faults.fault_at) {
    inject_fault(now);
  }
  if (config_.faults.fault_after_enabled && !fault_fired_ && enabled_at_ &&
      now >= *enabled_at_ + *config_.faults.fault_after_enabled) {
    inject_fault(now);
  }
  check_watchdog(now);
  update_master_brake();
  const auto period = std::chrono::milliseconds(od_.get(0x1017, 0));
  const bool silenced = config_.faults.silence_at && now >= *config_.faults.silence_at;
  if (period.count() > 0 && !silenced && now >= next_heartbeat_) {
    Frame f;
    if (canopen::encode_heartbeat(config_.node, nmt_, f) == canopen::Status::ok) {
      send_now(f);
    }
    next_heartbeat_ += period;
    if (next_heartbeat_ <= now) {
      next_heartbeat_ = now + period;  // fell behind (poll not called): no burst
    }
  }

  std::size_t n = 0;
  auto emit = [&](Outbox& box) {
    while (n < out.size() && box.front_ready(counters_.syncs, now)) {
      Frame f = box.front();
      box.pop();
      const FaultPlan& faults = config_.faults;
      if (faults.drop_probability > 0.0 &&
          std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < faults.drop_probability) {
        ++counters_.dropped;
        continue;
      }
      if (faults.corrupt_probability > 0.0 &&
          std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < faults.corrupt_probability) {
        ++counters_.corrupted;
        if ((rng_() & 1u) == 0 && f.len > 0) {
          const std::size_t byte = rng_() % f.len;
          f.data[byte] = static_cast<std::uint8_t>(f.data[byte] ^ (1u << (rng_() % 8)));
        } else if (f.len > 0) {
          f.len = is_fd(f) && f.len > 8
                      ? dlc_to_len(static_cast<std::uint8_t>(len_to_dlc(f.len) - 1))
                      : static_cast<std::uint8_t>(f.len - 1);
        } else {
          f.len = 1;
          f.data[0] = 0xFF;
        }
      }
      out[n++] = f;
      ++counters_.sent;
    }
  };
  emit(now_box_);
  emit(delayed_box_);
  emit(delayed_sdo_box_);
  return n;
}

}  // namespace kr210::can_backend
