// CanHardware fault reactions: which stop a fault class gets, the async-signal-safe emergency stop
// for crash handlers, and the test-only crash of the control thread.
#include "can_internal.hpp"

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <stdexcept>

namespace kr210::can_backend {

StopReaction stop_reaction(CanFault f) noexcept {
  switch (f) {
    case CanFault::emcy:
    case CanFault::drive_fault:
    case CanFault::drive_disabled:
    case CanFault::nmt_state:
      // One drive reported a problem over a bus that still carries every frame: the others can
      // follow the controller's jerk-limited stop, which keeps the arm on its path.
      return StopReaction::controller_stop;
    case CanFault::none:
    case CanFault::heartbeat_lost:
    case CanFault::tpdo_missing:
    case CanFault::bus_off:
    case CanFault::send_failed:
    case CanFault::receive_failed:
    case CanFault::position_overflow:
    case CanFault::not_active:
      break;
  }
  // The master can no longer trust the feedback or the delivery of setpoints (or has none to
  // give): every drive brakes on its own quick-stop ramp.
  return StopReaction::drive_quick_stop;
}

const char* to_string(StopReaction r) noexcept {
  switch (r) {
    case StopReaction::controller_stop:
      return "controller_stop";
    case StopReaction::drive_quick_stop:
      return "drive_quick_stop";
  }
  return "unknown";
}

void CanHardware::emergency_send(std::uint16_t controlword) noexcept {
  // Async-signal-safe: encode_pdo/encode_sync are pure functions on the stack, SocketCan::send is
  // send(2) plus lock-free counters; nothing here allocates or locks.
  for (int round = 0; round < 2; ++round) {  // a second round in case a frame met a full queue
    for (const Node& node : nodes_) {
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
              values[e] = static_cast<std::uint32_t>(node.stats.target_counts);
              break;
            case Field::digital_outputs:
              // Whatever the cycle sent: a dying master engages every master-managed brake.
              values[e] = config_.nodes[static_cast<std::size_t>(node.joint)].brake.mode ==
                                  config::CanBrakeMode::master
                              ? detail::kBrakeEngage
                              : 0u;
              break;
            default:
              values[e] = 0;
              break;
          }
        }
        Frame f;
        if (canopen::encode_pdo(pdo.cob_id, pdo.mapping, values, config_.fd, f) ==
            canopen::Status::ok) {
          (void)bus_->send(f);
        }
      }
    }
    Frame sync;
    if (canopen::encode_sync(0, sync) == canopen::Status::ok) {
      (void)bus_->send(sync);
    }
  }
}

bool CanHardware::emergency_stop() noexcept {
  if (!bus_ || !configured_) {
    return false;
  }
  const int saved_errno = errno;
  emergency_send(cia402::cw::kQuickStop);
  errno = saved_errno;
  return true;
}

bool CanHardware::emergency_disable() noexcept {
  if (!bus_ || !configured_) {
    return false;
  }
  const int saved_errno = errno;
  emergency_send(cia402::cw::kDisableVoltage);
  Frame f;
  if (canopen::encode_nmt(canopen::NmtCommand::enter_pre_operational, 0, f) ==
      canopen::Status::ok) {
    (void)bus_->send(f);
  }
  errno = saved_errno;
  return true;
}

namespace {
[[noreturn, gnu::noinline]] void throw_test_exception() {
  throw std::runtime_error("KR210_TEST_CRASH=throw: an exception escaping the control thread");
}
}  // namespace

void CanHardware::maybe_test_crash() noexcept {
  if (test_crash_kind_ == 0) {
    return;
  }
  const double since = std::chrono::duration<double>(detail::Clock::now() - active_since_).count();
  if (since < test_crash_after_s_) {
    return;
  }
  switch (test_crash_kind_) {
    case 1:
      std::raise(SIGSEGV);  // as a stray pointer would, on this (the control) thread
      break;
    case 2:
      std::abort();
    default:
      throw_test_exception();  // escapes a noexcept function: std::terminate
  }
}

}  // namespace kr210::can_backend
