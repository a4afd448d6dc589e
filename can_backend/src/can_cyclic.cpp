// CanHardware cyclic exchange (control thread; noexcept, allocation free): TPDOs, heartbeats and
// EMCYs in, the checks of read(), RPDOs and SYNC out.
#include "can_internal.hpp"
#include "kr210/can_backend/error_names.hpp"

namespace kr210::can_backend {

namespace {
using canopen::CobClass;
using canopen::NmtCommand;
using canopen::NmtState;
using canopen::SdoKind;
using canopen::SdoMessage;
using detail::Clock;
using namespace detail;  // NOLINT: the helpers of can_internal.hpp
}  // namespace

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
  node.last_rx = Clock::now();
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
              "node %d (joint A%d): EMCY error code 0x%04X (%s), error register 0x%02X",
              int{node.id}, joint + 1, unsigned{emcy.error_code}, names::emcy_name(emcy.error_code),
              unsigned{emcy.error_register});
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
  if (cycle_halted()) {
    return;  // emergency_stop() owns the bus now: nothing may re-enable a drive
  }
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
        case Field::digital_outputs:
          values[e] = brake_outputs(node, controlword);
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
  if (cycle_halted()) {
    return false;
  }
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
              "node %d (joint A%d): drive fault (statusword 0x%04X, state %s, last EMCY 0x%04X "
              "(%s))",
              int{node.id}, j + 1, unsigned{sw}, cia402::to_string(node.stats.state),
              unsigned{node.stats.last_emcy_code}, names::emcy_name(node.stats.last_emcy_code));
      } else if (node.stats.state != cia402::State::operation_enabled &&
                 !hold_allows(node.stats.state)) {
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

void CanHardware::send_master_heartbeat_if_due() noexcept {
  if (config_.master_heartbeat_ms <= 0 || !bus_) {
    return;
  }
  const auto now = Clock::now();
  if (now < next_master_heartbeat_) {
    return;
  }
  const auto period = std::chrono::milliseconds(config_.master_heartbeat_ms);
  next_master_heartbeat_ += period;
  if (next_master_heartbeat_ <= now) {
    next_master_heartbeat_ = now + period;  // the loop stalled: no burst of heartbeats
  }
  Frame f;
  if (canopen::encode_heartbeat(static_cast<canopen::NodeId>(config_.master_node_id),
                                NmtState::operational, f) != canopen::Status::ok) {
    return;
  }
  const TxResult r = bus_->send(f);
  if (r == TxResult::would_block) {
    ++stats_.tx_would_block;
  }
}

hal::ReturnType CanHardware::write(hal::Duration /*time*/, hal::Duration /*period*/) noexcept {
  if (!active_ || !bus_) {
    latch(CanFault::not_active, -1, "can: write before activate");
    return hal::ReturnType::error;
  }
  const Sending sending(*this);  // before the test crash: a crash inside write() is the case
  if (cycle_halted()) {
    latch(CanFault::not_active, -1, "can: halted by the crash stop (emergency_stop)");
    return hal::ReturnType::error;
  }
  maybe_test_crash();
  if (!cycle_started_.load(std::memory_order_relaxed)) {
    // The cycle takes the heartbeat over from the set-up bridge (which ends at this store).
    cycle_started_.store(true, std::memory_order_release);
    next_master_heartbeat_ = Clock::now();
  }
  // The master's heartbeat comes from the cycle itself: when the loop stops (crash, hang,
  // kill -9), it stops, and the drives' consumer (0x1016) stops them.
  send_master_heartbeat_if_due();
  const bool bus_cycle = writes_in_cycle_ == 0;
  writes_in_cycle_ = (writes_in_cycle_ + 1) % bus_divider_;
  update_gripper();
  if (!bus_cycle) {
    return fault_ == CanFault::none ? hal::ReturnType::ok : hal::ReturnType::error;
  }
  if (hold_phase_ != HoldPhase::none && fault_ == CanFault::none) {
    step_hold(steady_now());
  }
  const bool faulted = fault_ != CanFault::none;
  const bool all_quick_stop = faulted && stop_reaction(fault_) == StopReaction::drive_quick_stop;
  for (Node& node : nodes_) {
    const int j = node.joint;
    std::int32_t target = node.stats.target_counts;
    std::int32_t velocity = 0;
    if (all_quick_stop || (faulted && j == fault_joint_)) {
      // The drive brakes on its own quick-stop ramp (0x605A); the target is not followed.
      send_rpdos(node, cia402::cw::kQuickStop, target, 0);
      continue;
    }
    if (hold_phase_ != HoldPhase::none) {
      // Holding on the brakes: the drive holds where it was held, the command is not followed.
      send_rpdos(node, node.machine.last_controlword(), node.hold_target_counts, 0);
      continue;
    }
    std::int32_t counts = 0;
    if (position_to_counts(node.scale, command_.position_rad[j], counts) == UnitStatus::ok) {
      target = counts;
    } else {
      latch(CanFault::position_overflow, j,
            "node %d (joint A%d): commanded position does not fit the drive's int32 counts",
            int{node.id}, j + 1);
      send_rpdos(node, cia402::cw::kQuickStop, target, 0);
      continue;
    }
    std::int32_t v = 0;
    if (velocity_to_counts(node.scale, command_.velocity_ff_rad_s[j], v) == UnitStatus::ok) {
      velocity = v;
    }
    // After a fault of one drive the bus still works: the others follow the controller's
    // jerk-limited stop.
    send_rpdos(node, cia402::cw::kEnableOperation, target, velocity);
  }
  (void)send_sync();
  return fault_ == CanFault::none ? hal::ReturnType::ok : hal::ReturnType::error;
}

}  // namespace kr210::can_backend
