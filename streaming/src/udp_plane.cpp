#include "kr210/streaming/udp_plane.hpp"

#include "kr210/control/loop.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>

namespace kr210::streaming {
namespace {

in_addr resolve(const std::string& host, const char* what) {
  in_addr addr{};
  const std::string name = host == "localhost" ? "127.0.0.1" : host;
  if (inet_pton(AF_INET, name.c_str(), &addr) == 1) {
    return addr;
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(name.c_str(), nullptr, &hints, &found);
  if (rc != 0 || found == nullptr) {
    throw std::invalid_argument(std::string(what) + ": cannot resolve '" + host +
                                "' as an IPv4 address (" + gai_strerror(rc) + ")");
  }
  addr = reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr;
  freeaddrinfo(found);
  return addr;
}

}  // namespace

std::string Endpoint::text() const {
  return port == 0 ? host : host + ":" + std::to_string(port);
}

Endpoint parse_endpoint(const std::string& text, bool port_required, const char* what) {
  const std::string form = port_required ? "ADDR:PORT" : "ADDR[:PORT]";
  const auto colon = text.rfind(':');
  Endpoint e;
  e.host = colon == std::string::npos ? text : text.substr(0, colon);
  if (e.host.empty()) {
    throw std::invalid_argument(std::string(what) + ": '" + text + "' has no address (" + form +
                                ", e.g. 127.0.0.1:30201)");
  }
  if (colon == std::string::npos) {
    if (port_required) {
      throw std::invalid_argument(std::string(what) + ": '" + text + "' has no port (" + form +
                                  ", e.g. 127.0.0.1:30201)");
    }
  } else {
    const std::string p = text.substr(colon + 1);
    unsigned value = 0;
    const auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), value);
    if (p.empty() || ec != std::errc() || end != p.data() + p.size() || value > 65535) {
      throw std::invalid_argument(std::string(what) + ": port '" + p + "' in '" + text +
                                  "' is not a number in 0 .. 65535 (" + form + ")");
    }
    e.port = static_cast<std::uint16_t>(value);
  }
  (void)resolve(e.host, what);  // refuse a name that does not resolve now, at set-up
  return e;
}

UdpPlane::UdpPlane(StreamHook& hook, const PlaneConfig& config) : hook_(hook), config_(config) {
  peer_addr_ = resolve(config_.peer.host, "real-time peer");
  const in_addr listen_addr = resolve(config_.listen.host, "real-time listen address");
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) {
    throw std::runtime_error(std::string("real-time plane: socket: ") + std::strerror(errno));
  }
  const int size = config_.receive_buffer_bytes;
  (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(config_.listen.port);
  addr.sin_addr = listen_addr;
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("real-time plane: cannot bind " + config_.listen.text() + ": " +
                             std::strerror(err));
  }
  socklen_t len = sizeof addr;
  (void)::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  bound_port_ = ntohs(addr.sin_port);
}

UdpPlane::~UdpPlane() {
  stop();
  if (fd_ >= 0) {
    ::close(fd_);
  }
}

void UdpPlane::start() {
  if (running_.exchange(true)) {
    return;
  }
  thread_ = std::thread([this] { run(); });
}

void UdpPlane::stop() {
  running_.store(false);
  if (thread_.joinable()) {
    thread_.join();
  }
}

PlaneStatus UdpPlane::status() const {
  PlaneStatus s;
  s.listen = config_.listen.host + ":" + std::to_string(bound_port_);
  s.peer = config_.peer.text();
  s.running = running_.load();
  PlaneCounters& c = s.counters;
  c.received = received_.load();
  c.dropped_foreign = foreign_.load();
  c.dropped_oversized = oversized_.load();
  c.dropped_malformed = malformed_.load();
  c.ring_full = ring_full_.load();
  c.dropped = c.dropped_foreign + c.dropped_oversized + c.dropped_malformed + c.ring_full;
  c.late = late_.load();
  c.queries = queries_.load();
  c.replies = replies_.load();
  c.last_malformed = static_cast<DecodeStatus>(last_malformed_.load());
  s.loop = hook_.snapshot();
  s.stream = hook_.config();
  return s;
}

Verdict UdpPlane::handle(std::span<const std::uint8_t> bytes, std::size_t length,
                         const sockaddr_in& from, std::int64_t now_ns) noexcept {
  if (from.sin_family != AF_INET || from.sin_addr.s_addr != peer_addr_.s_addr ||
      (config_.peer.port != 0 && ntohs(from.sin_port) != config_.peer.port)) {
    foreign_.fetch_add(1, std::memory_order_relaxed);
    return Verdict::foreign;
  }
  if (length > kTargetSize || bytes.size() < length) {
    oversized_.fetch_add(1, std::memory_order_relaxed);
    return Verdict::oversized;
  }
  TargetSample sample;
  const DecodeStatus decoded = decode_target(bytes.first(length), sample.target);
  if (decoded != DecodeStatus::ok) {
    malformed_.fetch_add(1, std::memory_order_relaxed);
    last_malformed_.store(static_cast<std::uint8_t>(decoded), std::memory_order_relaxed);
    return Verdict::malformed;
  }
  // Serial-number order (RFC 1982 style), within a window: newer, and no further ahead than a
  // peer sending at kMaxPeerRateHz could have got since the last accepted target (plus a few).
  // One datagram, forged or not, can then move the window only that far, and the genuine stream
  // catches up within a few datagrams instead of being "late" until it falls silent.
  const std::int64_t since_ns = now_ns - last_accept_ns_;
  if (have_sequence_ && since_ns < kSequenceResetNs) {
    const std::uint32_t ahead = sample.target.sequence - last_sequence_;
    const std::int64_t window =
        kSequenceSlack + std::max<std::int64_t>(since_ns, 0) * kMaxPeerRateHz / 1'000'000'000;
    if (ahead == 0 || static_cast<std::int64_t>(ahead) > window) {
      late_.fetch_add(1, std::memory_order_relaxed);
      return Verdict::late;
    }
  }
  if (sample.target.type == TargetType::query) {
    // Answered, but the window stays: only targets move it.
    queries_.fetch_add(1, std::memory_order_relaxed);
    if (fd_ >= 0) {
      reply(from);
    }
    return Verdict::query;
  }
  sample.received_ns = now_ns;
  if (!hook_.offer(sample)) {
    ring_full_.fetch_add(1, std::memory_order_relaxed);
    return Verdict::ring_full;
  }
  have_sequence_ = true;
  last_sequence_ = sample.target.sequence;
  last_accept_ns_ = now_ns;
  received_.fetch_add(1, std::memory_order_relaxed);
  if (fd_ >= 0) {
    reply(from);
  }
  return Verdict::received;
}

void UdpPlane::reply(const sockaddr_in& to) noexcept {
  const LoopSideState loop = hook_.snapshot();
  StateReply r;
  r.plane = loop.mode;
  r.safety = loop.safety;
  r.fault = loop.fault;
  r.sequence = loop.last_sequence;
  r.cycle = loop.cycle;
  r.t_s = loop.t_s;
  for (int j = 0; j < kNumJoints; ++j) {
    const auto i = static_cast<std::size_t>(j);
    r.q[i] = loop.q[j];
    r.qd[i] = loop.qd[j];
    r.q_cmd[i] = loop.q_cmd[j];
  }
  if (loop.q.allFinite()) {
    const kinematics::Pose tcp = kinematics::forward(hook_.model(), loop.q);
    const Eigen::Vector3d rpy = kinematics::rpy_from_rotation(tcp.linear());
    for (int k = 0; k < 3; ++k) {
      r.tcp_xyz[static_cast<std::size_t>(k)] = tcp.translation()[k];
      r.tcp_rpy[static_cast<std::size_t>(k)] = rpy[k];
    }
  }
  r.received = static_cast<std::uint32_t>(received_.load(std::memory_order_relaxed));
  r.dropped = static_cast<std::uint32_t>(
      foreign_.load(std::memory_order_relaxed) + oversized_.load(std::memory_order_relaxed) +
      malformed_.load(std::memory_order_relaxed) + ring_full_.load(std::memory_order_relaxed));
  r.late = static_cast<std::uint32_t>(late_.load(std::memory_order_relaxed));
  std::array<std::uint8_t, kStateSize> out{};
  encode_state(r, out);
  if (::sendto(fd_, out.data(), out.size(), MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to),
               sizeof to) == static_cast<ssize_t>(out.size())) {
    replies_.fetch_add(1, std::memory_order_relaxed);
  }
}

void UdpPlane::run() noexcept {
  // One byte more than the largest datagram UDP carries is not needed: MSG_TRUNC reports the
  // real length of a longer one, which is all the oversized check uses.
  std::array<std::uint8_t, 2048> buffer{};
  while (running_.load(std::memory_order_relaxed)) {
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, 50);
    if (ready <= 0) {
      continue;  // timeout or EINTR: look at running_ again
    }
    for (;;) {
      sockaddr_in from{};
      socklen_t from_len = sizeof from;
      const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT | MSG_TRUNC,
                                   reinterpret_cast<sockaddr*>(&from), &from_len);
      if (n < 0) {
        break;  // EAGAIN: drained (other errors: poll again)
      }
      const auto length = static_cast<std::size_t>(n);
      const std::size_t kept = std::min(length, buffer.size());
      (void)handle(std::span<const std::uint8_t>(buffer.data(), kept), length, from,
                   control::monotonic_now_ns());
    }
  }
}

}  // namespace kr210::streaming
