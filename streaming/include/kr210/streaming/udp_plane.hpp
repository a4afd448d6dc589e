#pragma once
/// The socket side of the real-time plane: one UDP socket, one receiver thread.
///
/// The receiver waits on the socket (poll, 50 ms ticks to notice stop()), and for every datagram:
/// drops it unless it comes from the configured peer (address, and port if one was given:
/// `dropped_foreign`), or is longer than a target (`dropped_oversized`, the kernel reports the
/// full length), or fails decode_target (`dropped_malformed`); a target whose sequence is not
/// newer than the last accepted one, or further ahead of it than kSequenceSlack plus what a peer
/// at kMaxPeerRateHz could have sent since, is `late` and dropped (after kSequenceResetNs without
/// an accepted target any sequence is accepted again: a restarted peer starts anew); a state
/// query is answered and goes no further (`queries`; it does not move the sequence window);
/// otherwise it goes to the loop through StreamHook's lock-free ring (`ring_full` if the loop does
/// not drain it) and is `received`. Each received target is answered at once with a state datagram
/// to the sender's address, built from the loop's newest published state (no I/O ever happens on
/// the control thread). IPv4 only.

#include "kr210/streaming/stream_hook.hpp"

#include <netinet/in.h>

#include <atomic>
#include <cstdint>
#include <span>
#include <string>
#include <thread>

namespace kr210::streaming {

/// An IPv4 address and a port (0: any port, for a peer).
struct Endpoint {
  std::string host = "127.0.0.1";
  std::uint16_t port = 0;
  [[nodiscard]] std::string text() const;  ///< "host:port", or "host" when port is 0
};

/// Parses "ADDR:PORT" or, when !port_required, "ADDR" too ("localhost" means 127.0.0.1).
/// Throws std::invalid_argument naming `what` (e.g. "--rt-listen"), the text and the form allowed.
[[nodiscard]] Endpoint parse_endpoint(const std::string& text, bool port_required,
                                      const char* what);

struct PlaneConfig {
  Endpoint listen{"127.0.0.1", 0};  ///< where the socket is bound (port 0: any free port)
  Endpoint peer{"127.0.0.1", 0};    ///< the one sender accepted (port 0: any port of that host)
  int receive_buffer_bytes = 1 << 20;
};

struct PlaneCounters {
  std::uint64_t received = 0;  ///< targets handed to the loop
  std::uint64_t dropped = 0;   ///< the sum of the four below
  std::uint64_t dropped_foreign = 0;
  std::uint64_t dropped_oversized = 0;
  std::uint64_t dropped_malformed = 0;
  std::uint64_t ring_full = 0;
  std::uint64_t late = 0;     ///< sequence not newer than the last accepted (not used)
  std::uint64_t queries = 0;  ///< state queries answered (not counted in received)
  std::uint64_t replies = 0;
  DecodeStatus last_malformed = DecodeStatus::ok;
};

struct PlaneStatus {
  std::string listen;  ///< the bound address, "127.0.0.1:30201"
  std::string peer;
  bool running = false;
  PlaneCounters counters{};
  LoopSideState loop{};
  StreamConfig stream{};
};

/// A peer silent this long [ns] may restart its sequence numbers.
inline constexpr std::int64_t kSequenceResetNs = 500'000'000;
/// The fastest peer the sequence window allows for (the loop's highest rate) [Hz], and how many
/// sequence numbers ahead of that a target may still be (lost datagrams, clock granularity).
inline constexpr std::int64_t kMaxPeerRateHz = 4000;
inline constexpr std::int64_t kSequenceSlack = 8;

/// What happened to one datagram.
enum class Verdict : std::uint8_t {
  received,
  query,
  foreign,
  oversized,
  malformed,
  late,
  ring_full
};

class UdpPlane {
 public:
  /// Binds the socket (throws std::runtime_error naming the address and errno text). The hook
  /// must outlive the plane.
  UdpPlane(StreamHook& hook, const PlaneConfig& config);
  UdpPlane(const UdpPlane&) = delete;
  UdpPlane& operator=(const UdpPlane&) = delete;
  UdpPlane(UdpPlane&&) = delete;
  UdpPlane& operator=(UdpPlane&&) = delete;
  ~UdpPlane();

  /// Starts the receiver thread (set-up thread). Idempotent.
  void start();
  /// Stops and joins it. Idempotent.
  void stop();

  [[nodiscard]] std::uint16_t port() const noexcept { return bound_port_; }
  /// Counters and the loop side (any thread).
  [[nodiscard]] PlaneStatus status() const;

  /// The receiver's work on one datagram of `length` bytes (which may exceed bytes.size(): the
  /// datagram was truncated) from `from`; replies are sent when a socket is open. Receiver thread
  /// only (or a test/fuzzer without the thread).
  Verdict handle(std::span<const std::uint8_t> bytes, std::size_t length, const sockaddr_in& from,
                 std::int64_t now_ns) noexcept;

 private:
  void run() noexcept;
  void reply(const sockaddr_in& to) noexcept;

  StreamHook& hook_;
  const PlaneConfig config_;
  int fd_ = -1;
  std::uint16_t bound_port_ = 0;
  in_addr peer_addr_{};
  std::thread thread_;
  std::atomic<bool> running_{false};

  // Written by the receiver, read anywhere.
  std::atomic<std::uint64_t> received_{0}, foreign_{0}, oversized_{0}, malformed_{0}, ring_full_{0},
      late_{0}, queries_{0}, replies_{0};
  std::atomic<std::uint8_t> last_malformed_{0};
  bool have_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
  std::int64_t last_accept_ns_ = 0;
};

}  // namespace kr210::streaming
