#pragma once
/// kr210::can_backend::SocketCan: the one class that touches the Linux SocketCAN socket.
///
/// A raw AF_CAN socket bound to one interface (vcan0, can0), non-blocking, with receive filters
/// for the COB-IDs we consume, controller error frames enabled (bus-off, error-passive, controller
/// problems are reported, not ignored), kernel receive timestamps (SO_TIMESTAMPNS) and the
/// kernel's receive-queue drop counter (SO_RXQ_OVFL). CAN FD is enabled when asked for and the
/// interface's MTU is CANFD_MTU (72).
///
///   auto opened = SocketCan::open({.interface = "vcan0", .filters = {{0x180, 0x780}}});
///   if (!opened) throw std::runtime_error(opened.error);
///   SocketCan bus = std::move(*opened.socket);
///   bus.send(frame);                       // control thread, noexcept, no allocation
///   while (bus.receive(rx, stamp) == RxResult::frame) { ... }
///
/// Threads: open() and the options run at set-up (may allocate, return an error message).
/// send/receive/counters are noexcept, allocation free and never block; one thread may send while
/// another receives (the kernel socket is thread-safe; the counters each have one writer).
/// wait_readable() blocks (poll) and is for set-up code and the drive emulator, not the cycle.

#include "kr210/can_backend/frame.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace kr210::can_backend {

/// A receive filter: a frame is accepted when (frame id & mask) == (id & mask), as CAN_RAW_FILTER.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = kStdIdMask;
  bool extended = false;  ///< match 29-bit identifiers instead of 11-bit ones
};

struct SocketCanOptions {
  std::string interface = "vcan0";
  /// Accepted identifiers; empty = every data frame. Error frames pass regardless.
  std::vector<CanFilter> filters;
  /// Enable CAN FD frames when the interface's MTU allows it (CANFD_MTU, `ip link set ... mtu 72`).
  bool fd = true;
  /// Require CAN FD: open() fails when the interface is classical-only.
  bool require_fd = false;
  /// Receive controller error frames (bus-off, error-passive, ...). Only a test would turn it off.
  bool error_frames = true;
  /// Kernel receive buffer [byte]; 0 keeps the kernel default.
  int receive_buffer_bytes = 0;
};

enum class TxResult : std::uint8_t {
  ok,
  would_block,  ///< the interface queue is full (counted as dropped)
  invalid,      ///< the frame is malformed, or FD while FD is not enabled (nothing sent)
  failed,       ///< the kernel refused it (interface down, bus-off, ...): see last_errno()
};

enum class RxResult : std::uint8_t {
  frame,        ///< a data frame was received
  error_frame,  ///< a controller error frame (kFlagErr set, id = error class): see decode_bus_error
  none,         ///< nothing pending
  failed,       ///< the socket reported an error (interface gone, ...): see last_errno()
};

[[nodiscard]] const char* to_string(TxResult r) noexcept;
[[nodiscard]] const char* to_string(RxResult r) noexcept;

/// What a controller error frame reports (linux/can/error.h, decoded).
struct BusError {
  bool bus_off = false;
  bool error_passive = false;  ///< rx or tx error counter reached error passive
  bool error_warning = false;  ///< rx or tx error counter reached warning level
  bool controller_problem = false;
  bool rx_overflow = false;  ///< controller or kernel receive buffer overflow
  bool tx_timeout = false;
  bool lost_arbitration = false;
  bool protocol_violation = false;
  bool no_ack = false;
  bool bus_error = false;
  bool restarted = false;  ///< the controller restarted after bus-off
  bool back_to_error_active = false;
  /// Bus-off or error-passive: the controller can no longer take part in the bus reliably.
  [[nodiscard]] bool severe() const noexcept { return bus_off || error_passive; }
};

/// Decodes an error frame received with RxResult::error_frame; all false for a data frame.
[[nodiscard]] BusError decode_bus_error(const Frame& error_frame) noexcept;
/// The most severe condition of an error frame as a short phrase ("bus-off", "error-passive",
/// "controller problem", ...). Static string.
[[nodiscard]] const char* describe_bus_error(const Frame& error_frame) noexcept;

/// Error-frame classes (the id of an error frame), for tests that inject one on a vcan.
namespace bus_error_class {
inline constexpr std::uint32_t kTxTimeout = 0x001;
inline constexpr std::uint32_t kLostArbitration = 0x002;
inline constexpr std::uint32_t kController = 0x004;  ///< details in data[1]
inline constexpr std::uint32_t kProtocol = 0x008;
inline constexpr std::uint32_t kTransceiver = 0x010;
inline constexpr std::uint32_t kNoAck = 0x020;
inline constexpr std::uint32_t kBusOff = 0x040;
inline constexpr std::uint32_t kBusError = 0x080;
inline constexpr std::uint32_t kRestarted = 0x100;
}  // namespace bus_error_class

/// Counters since open(). Each is written by one thread (send or receive side) and may be read
/// from any thread.
struct SocketCanCounters {
  std::uint64_t sent = 0;      ///< frames handed to the kernel
  std::uint64_t received = 0;  ///< data frames received
  std::uint64_t errors = 0;    ///< error frames received, plus send/receive failures
  /// Frames lost: kernel receive-queue drops (the kernel reports them with the next frame
  /// received after the loss), a full transmit queue, unreadable frames from the kernel.
  std::uint64_t dropped = 0;
};

class SocketCan {
 public:
  struct Opened;

  /// Opens and binds the socket. On failure `socket` is empty and `error` says why in words a
  /// user can act on (no AF_CAN in this kernel, interface missing or down, not a CAN interface,
  /// no CAN FD). Set-up only: allocates.
  [[nodiscard]] static Opened open(const SocketCanOptions& options);

  SocketCan(const SocketCan&) = delete;
  SocketCan& operator=(const SocketCan&) = delete;
  SocketCan(SocketCan&& other) noexcept;
  SocketCan& operator=(SocketCan&& other) noexcept;
  ~SocketCan();

  /// Sends one frame without blocking. Any thread (one sender at a time); no allocation.
  [[nodiscard]] TxResult send(const Frame& frame) noexcept;

  /// Sends an error frame (kFlagErr, id = bus_error_class bits, 8 data bytes) as a controller
  /// would report it. Only virtual interfaces pass it on: this is how tests inject bus-off on a
  /// vcan, where a real bus-off cannot happen.
  [[nodiscard]] TxResult inject_error_frame(std::uint32_t error_class,
                                            const std::array<std::uint8_t, 8>& data) noexcept;

  /// Takes one pending frame without blocking. `stamp` is the kernel's receive time
  /// (CLOCK_REALTIME, ns since the epoch). One receiver thread; no allocation.
  [[nodiscard]] RxResult receive(Frame& frame, std::chrono::nanoseconds& stamp) noexcept;

  /// Blocks until a frame is pending or `timeout` passes; true when readable. Not for the cycle.
  [[nodiscard]] bool wait_readable(std::chrono::nanoseconds timeout) const noexcept;

  [[nodiscard]] SocketCanCounters counters() const noexcept;
  [[nodiscard]] bool fd_enabled() const noexcept { return fd_enabled_; }
  [[nodiscard]] int mtu() const noexcept { return mtu_; }
  [[nodiscard]] const std::string& interface() const noexcept { return interface_; }
  /// errno of the last failed send or receive (0 when none).
  [[nodiscard]] int last_errno() const noexcept {
    return last_errno_.load(std::memory_order_relaxed);
  }
  /// The socket's file descriptor, for poll() loops (the drive emulator). Do not read from it.
  [[nodiscard]] int native_handle() const noexcept { return fd_; }

 private:
  SocketCan(int fd, std::string interface, int mtu, bool fd_enabled) noexcept;
  void close_() noexcept;

  int fd_ = -1;
  std::string interface_;
  int mtu_ = 0;
  bool fd_enabled_ = false;
  std::uint32_t kernel_drops_ = 0;  // last SO_RXQ_OVFL value seen (receive thread)
  std::atomic<std::uint64_t> sent_{0};
  std::atomic<std::uint64_t> received_{0};
  std::atomic<std::uint64_t> rx_errors_{0};
  std::atomic<std::uint64_t> tx_errors_{0};
  std::atomic<std::uint64_t> rx_dropped_{0};
  std::atomic<std::uint64_t> tx_dropped_{0};
  std::atomic<int> last_errno_{0};
};

struct SocketCan::Opened {
  std::optional<SocketCan> socket;
  std::string error;  ///< why open() failed; empty on success
  explicit operator bool() const noexcept { return socket.has_value(); }
};

}  // namespace kr210::can_backend
