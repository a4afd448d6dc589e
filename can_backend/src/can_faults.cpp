// CanHardware fault reactions: which stop a fault class gets, the async-signal-safe emergency stop
// for crash handlers, and the test-only crash of the control thread.
#include "can_internal.hpp"

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <stdexcept>
#include <thread>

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
  // The latch first: from here on no cycle sends an RPDO or a SYNC (send_rpdos, send_sync), so
  // nothing the loop computes can re-enable a drive after the quick stop (quick_stop_option 5..8
  // keeps a drive in Quick stop active, where "enable operation" would take it back, CiA 402
  // transition 16). A cycle already past its check finishes first: wait for it, at most 5 ms (it
  // may be this very thread, crashed inside write()).
  halt_cycle();
  const int saved_errno = errno;
  for (int i = 0; i < 50 && sending_.load(std::memory_order_seq_cst) > 0; ++i) {
    timespec tick{0, 100'000};
    (void)nanosleep(&tick, nullptr);
  }
  if (!bus_ || !configured_) {
    errno = saved_errno;
    return false;
  }
  emergency_send(cia402::cw::kQuickStop);
  timespec pause{0, kEmergencyPauseMs * 1'000'000L};
  (void)nanosleep(&pause, nullptr);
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

// A runaway recursion, as a parser fed a deeply nested input would run: each frame keeps 4 KiB
// alive, so the guard page is hit after a few thousand calls (volatile: not optimised away).
[[gnu::noinline]] int overflow_stack(int depth) {
  if (depth < 0) {
    return 0;  // never: only keeps the compiler from calling the recursion infinite
  }
  volatile char frame[4096];
  frame[0] = static_cast<char>(depth);
  return overflow_stack(depth + 1) + frame[0];
}
}  // namespace

void CanHardware::set_test_crash(int kind, double after_s) {
  test_crash_kind_ = kind;
  test_crash_after_s_ = after_s;
  if (kind != 5) {
    return;
  }
  test_crash_kind_ = 0;  // the loop itself does not crash
  std::thread([this, after_s] {
    while (!cycle_started_.load() ||
           std::chrono::duration<double>(detail::Clock::now() - active_since_).count() < after_s) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    std::raise(SIGSEGV);  // on this thread: the control loop keeps running meanwhile
  }).detach();
}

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
    case 4:
      (void)overflow_stack(0);
      break;
    default:
      throw_test_exception();  // escapes a noexcept function: std::terminate
  }
}

}  // namespace kr210::can_backend
