#include "kr210/rsi_backend/rsi_hardware.hpp"

#include "kr210/rsi_backend/axes.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ctime>
#include <string>

namespace kr210::rsi {
namespace {

std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Waits until the socket is readable or `timeout_ns` passed; false on timeout.
bool wait_readable(int fd, std::int64_t timeout_ns) noexcept {
  if (timeout_ns < 0) {
    timeout_ns = 0;
  }
  pollfd p{fd, POLLIN, 0};
  timespec ts{static_cast<time_t>(timeout_ns / 1'000'000'000),
              static_cast<long>(timeout_ns % 1'000'000'000)};
  const int r = ppoll(&p, 1, &ts, nullptr);
  return r > 0 && (p.revents & POLLIN) != 0;
}

/// The IPOC of a packet the parser refused, where it can still be read: the KRC counts a reply
/// only when it carries the IPOC of its packet.
bool find_ipoc(std::string_view text, std::uint64_t& ipoc) noexcept {
  const std::size_t open = text.find("<IPOC>");
  if (open == std::string_view::npos) {
    return false;
  }
  const char* first = text.data() + open + 6;
  const char* last = text.data() + text.size();
  const auto [end, ec] = std::from_chars(first, last, ipoc);
  return ec == std::errc() && end != first &&
         std::string_view(end, last - end).starts_with("</IPOC>");
}

std::string errno_text() {
  return std::strerror(errno);
}

}  // namespace

RsiHardware::RsiHardware(config::RsiConfig config)
    : config_(std::move(config)),
      period_ns_(static_cast<std::int64_t>(config_.cycle_ms) * 1'000'000) {}

RsiHardware::~RsiHardware() {
  stop_keeper();
  if (fd_ >= 0) {
    ::close(fd_);
  }
}

hal::Duration RsiHardware::paced_period() const noexcept {
  return hal::Duration{period_ns_};
}

hal::Status RsiHardware::configure() {
  if (fd_ >= 0) {
    return hal::Status::success();
  }
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(config_.listen_port));
  if (inet_pton(AF_INET, config_.listen_address.c_str(), &addr.sin_addr) != 1) {
    return hal::Status::failure("rsi: listen address '" + config_.listen_address +
                                "' is not an IPv4 address (rsi.yaml listen.address)");
  }
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) {
    return hal::Status::failure("rsi: socket: " + errno_text());
  }
  const int one = 1;
  (void)setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const std::string why = errno_text();
    ::close(fd_);
    fd_ = -1;
    return hal::Status::failure("rsi: cannot bind " + config_.listen_address + ":" +
                                std::to_string(config_.listen_port) + ": " + why +
                                " (is another driver running? is the address this PC's on the "
                                "RSI subnet?)");
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  if (getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len) == 0) {
    bound_port_ = ntohs(bound.sin_port);
  }
  return hal::Status::success();
}

hal::Status RsiHardware::activate() {
  if (fd_ < 0) {
    return hal::Status::failure("rsi: configure() first");
  }
  stop_keeper();
  const std::int64_t until =
      now_ns() + static_cast<std::int64_t>(config_.first_packet_timeout_s * 1e9);
  pending_ = Pending::none;
  while (pending_ != Pending::valid) {
    const std::int64_t left = until - now_ns();
    if (left <= 0) {
      return hal::Status::failure(
          "rsi: no <Rob> packet from the KRC on " + config_.listen_address + ":" +
          std::to_string(bound_port_) + " within " +
          std::to_string(config_.first_packet_timeout_s) +
          " s (is the KRL program at RSI_ON? is the ethernet XML's IP/PORT this PC's? "
          "see docs/rsi.md, First day with a KR C4)");
    }
    if (wait_readable(fd_, left)) {
      (void)drain(now_ns());
    }
  }
  if (!packet_.has_aipos) {
    return hal::Status::failure(
        "rsi: the KRC's packets carry no AIPos: add DEF_AIPos to the ethernet XML's <SEND> list");
  }
  if (config_.reference == config::RsiReference::aspos && !packet_.has_aspos) {
    return hal::Status::failure(
        "rsi: ak_reference aspos, but the KRC's packets carry no ASPos: add DEF_ASPos to the "
        "ethernet XML's <SEND> list, or set ak_reference: aipos");
  }
  reference_deg_ =
      config_.reference == config::RsiReference::aspos ? packet_.aspos_deg : packet_.aipos_deg;
  ak_deg_ = Axes{};
  state_ = hal::JointState{};
  state_.position_rad = kuka_to_joints(config_.axes, packet_.aipos_deg);
  state_.drive.fill(hal::DriveStatus::enabled);
  last_q_ = state_.position_rad;
  last_q_ns_ = pending_ns_;
  last_packet_ns_ = pending_ns_;
  last_begin_ns_ = pending_ns_;
  command_ = hal::JointCommand{};
  command_.position_rad = kuka_to_joints(config_.axes, reference_deg_);
  gripper_state_ = hal::GripperState{};
  gripper_state_.done = true;
  silent_ = false;
  missed_in_row_ = 0;
  clear_error();
  if (!send_reply(pending_ipoc_, false)) {
    return hal::Status::failure("rsi: cannot answer the KRC: " + errno_text());
  }
  keeper_stop_.store(false);
  keeper_ = std::thread([this] { keeper_main(); });
  return hal::Status::success();
}

void RsiHardware::keeper_main() noexcept {
  // Answers with the start correction until the loop takes over (wait_cycle).
  while (!keeper_stop_.load(std::memory_order_acquire)) {
    if (!wait_readable(fd_, 1'000'000)) {
      continue;
    }
    const std::int64_t now = now_ns();
    if (drain(now) != Pending::none) {
      last_begin_ns_ = pending_ns_;
      last_packet_ns_ = pending_ns_;
      (void)send_reply(pending_ipoc_, false);
    }
  }
}

void RsiHardware::stop_keeper() noexcept {
  keeper_stop_.store(true, std::memory_order_release);
  if (keeper_.joinable()) {
    keeper_.join();
  }
}

RsiHardware::Pending RsiHardware::drain(std::int64_t now) noexcept {
  for (;;) {
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, rx_.data(), rx_.size(), MSG_DONTWAIT | MSG_TRUNC,
                                 reinterpret_cast<sockaddr*>(&from), &len);
    if (n < 0) {
      break;  // EAGAIN: nothing more waiting (or an error the next wait sees again)
    }
    const std::size_t size = static_cast<std::size_t>(n) > kMaxPacketBytes + 1
                                 ? kMaxPacketBytes + 1
                                 : static_cast<std::size_t>(n);
    const std::string_view text(rx_.data(), size);
    RobPacket p;
    const ParseError e = parse_rob(text, p);
    std::uint64_t ipoc = p.ipoc;
    const bool valid = e == ParseError::none;
    if (!valid) {
      counters_.malformed.fetch_add(1, std::memory_order_relaxed);
      if (!find_ipoc(text, ipoc)) {
        continue;  // nothing to answer it with
      }
    }
    const std::uint64_t last = counters_.last_ipoc.load(std::memory_order_relaxed);
    if (have_peer_ && ipoc <= last) {
      counters_.duplicates.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    counters_.last_ipoc.store(ipoc, std::memory_order_relaxed);
    std::memcpy(peer_.data(), &from, sizeof from);
    have_peer_ = true;
    pending_ipoc_ = ipoc;
    pending_ns_ = now;
    if (valid) {
      counters_.packets.fetch_add(1, std::memory_order_relaxed);
      if (p.has_delay) {
        const std::uint64_t before = counters_.krc_delay.load(std::memory_order_relaxed);
        if (p.delay > before) {
          counters_.delay_increases.fetch_add(1, std::memory_order_relaxed);
        }
        counters_.krc_delay.store(p.delay, std::memory_order_relaxed);
      }
      packet_ = p;
      pending_ = Pending::valid;
    } else {
      pending_ = Pending::malformed;
    }
  }
  return pending_;
}

bool RsiHardware::wait_cycle(hal::Duration timeout, std::int64_t& begin_ns) noexcept {
  if (keeper_.joinable()) {
    stop_keeper();  // the loop answers from now on
  }
  const std::int64_t until = now_ns() + timeout.count();
  while (pending_ == Pending::none) {
    const std::int64_t left = until - now_ns();
    if (left <= 0 || !wait_readable(fd_, left)) {
      return false;
    }
    (void)drain(now_ns());
  }
  begin_ns = pending_ns_;
  if (last_begin_ns_ != 0) {
    // Cycles of the KRC that passed without a reply: lost, or stale in the socket.
    const double cycles =
        static_cast<double>(pending_ns_ - last_begin_ns_) / static_cast<double>(period_ns_);
    const auto gaps = static_cast<std::int64_t>(std::llround(cycles)) - 1;
    if (gaps > 0) {
      counters_.missed.fetch_add(static_cast<std::uint64_t>(gaps), std::memory_order_relaxed);
      missed_in_row_ += static_cast<int>(gaps);
    } else {
      missed_in_row_ = 0;
    }
  }
  last_begin_ns_ = pending_ns_;
  return true;
}

hal::ReturnType RsiHardware::read(hal::Duration time, hal::Duration /*period*/) noexcept {
  if (pending_ == Pending::valid) {
    const hal::JointVector q = kuka_to_joints(config_.axes, packet_.aipos_deg);
    const double dt = static_cast<double>(pending_ns_ - last_q_ns_) * 1e-9;
    if (dt > 0.0) {
      state_.velocity_rad_s = (q - last_q_) / dt;
    }
    last_q_ = q;
    last_q_ns_ = pending_ns_;
    state_.position_rad = q;
    state_.stamp = time;
    last_packet_ns_ = pending_ns_;
    silent_ = false;
  } else if (pending_ == Pending::malformed) {
    last_packet_ns_ = pending_ns_;  // the KRC is there; its feedback this cycle is not
  } else {
    const double quiet_s = static_cast<double>(now_ns() - last_packet_ns_) * 1e-9;
    if (quiet_s > config_.silence_timeout_s) {
      silent_ = true;
      set_error("rsi_silent: no <Rob> from the KRC for %.0f ms (silence_timeout_s %.3f)",
                quiet_s * 1e3, config_.silence_timeout_s);
      return hal::ReturnType::error;
    }
  }
  if (config_.missed_cycle == config::RsiMissedCycle::fault &&
      missed_in_row_ >= config_.max_missed_consecutive) {
    set_error(
        "rsi_missed: %d KRC cycles in a row without a reply (missed_cycle.max_consecutive %d)",
        missed_in_row_, config_.max_missed_consecutive);
    return hal::ReturnType::error;
  }
  return hal::ReturnType::ok;
}

hal::ReturnType RsiHardware::write(hal::Duration /*time*/, hal::Duration /*period*/) noexcept {
  // No gripper I/O over RSI: a new open/close is counted (reported), busy for one cycle, then
  // done, a close "holding" (as an ideal gripper would), so a sequence's gripper steps complete.
  const hal::GripperAction action = gripper_command_.action;
  if (action == hal::GripperAction::hold) {
    gripper_state_.done = true;
  } else if (action != last_gripper_) {
    last_gripper_ = action;
    counters_.gripper_actions.fetch_add(1, std::memory_order_relaxed);
    gripper_state_.done = false;
  } else {
    gripper_state_.done = true;
    gripper_state_.holding = action == hal::GripperAction::close;
  }
  if (pending_ == Pending::none) {
    return hal::ReturnType::ok;  // nothing to answer (read reports the silence)
  }
  hal::ReturnType result = hal::ReturnType::ok;
  // After emergency_stop() the correction is frozen: the KRC keeps getting answers that hold the
  // arm where it is (a stop the KRC brakes to on its own would need the silence to reach its
  // Timeout first), and no new target can reach it.
  if (pending_ == Pending::valid && !cycle_halted()) {
    const Axes cmd = joints_to_kuka(config_.axes, command_.position_rad);
    Axes ak{};
    int outside = -1;
    for (std::size_t i = 0; i < 6; ++i) {
      ak[i] = cmd[i] - reference_deg_[i];
      constexpr double kSlack = 1e-9;  // rounding of the angle conversions
      if (!std::isfinite(ak[i]) || ak[i] < config_.axiscorr_lower_deg[i] - kSlack ||
          ak[i] > config_.axiscorr_upper_deg[i] + kSlack) {
        outside = static_cast<int>(i);
        break;
      }
    }
    if (outside >= 0) {
      const auto i = static_cast<std::size_t>(outside);
      counters_.refused.fetch_add(1, std::memory_order_relaxed);
      set_error("rsi_axiscorr: A%d correction %.3f deg outside AXISCORR [%.1f, %.1f] deg; not sent",
                outside + 1, ak[i], config_.axiscorr_lower_deg[i], config_.axiscorr_upper_deg[i]);
      result = hal::ReturnType::error;
    } else {
      ak_deg_ = ak;
    }
  }
  // A malformed packet or a refused correction: answered with the last correction sent.
  if (!send_reply(pending_ipoc_, false)) {
    set_error("rsi: sendto the KRC failed: %s", std::strerror(errno));
    return hal::ReturnType::error;
  }
  return result;
}

bool RsiHardware::send_reply(std::uint64_t ipoc, bool stop) noexcept {
  const std::size_t n = write_sen(tx_, config_.sentype, ak_deg_, ipoc, stop);
  pending_ = Pending::none;
  if (n == 0 || !have_peer_) {
    return false;
  }
  const ssize_t sent = ::sendto(
      fd_, tx_.data(), n, 0, reinterpret_cast<const sockaddr*>(peer_.data()), sizeof(sockaddr_in));
  if (now_ns() - pending_ns_ > period_ns_) {
    counters_.late.fetch_add(1, std::memory_order_relaxed);
  }
  if (sent != static_cast<ssize_t>(n)) {
    return false;
  }
  counters_.replies.fetch_add(1, std::memory_order_relaxed);
  return true;
}

hal::Status RsiHardware::deactivate() {
  stop_keeper();
  if (fd_ < 0) {
    return hal::Status::success();
  }
  // End the correction phase: the next packet is answered with the last correction and
  // <Stop>1</Stop>, so RSI_MOVECORR() returns on the KRC.
  const std::int64_t until = now_ns() + 5 * period_ns_ + 20'000'000;
  while (pending_ == Pending::none && now_ns() < until) {
    if (wait_readable(fd_, until - now_ns())) {
      (void)drain(now_ns());
    }
  }
  if (pending_ != Pending::none) {
    (void)send_reply(pending_ipoc_, true);
  }
  return hal::Status::success();
}

hal::Status RsiHardware::shutdown() {
  stop_keeper();
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  return hal::Status::success();
}

RsiCounters RsiHardware::counters() const noexcept {
  RsiCounters c;
  c.packets = counters_.packets.load();
  c.replies = counters_.replies.load();
  c.malformed = counters_.malformed.load();
  c.duplicates = counters_.duplicates.load();
  c.missed = counters_.missed.load();
  c.late = counters_.late.load();
  c.delay_increases = counters_.delay_increases.load();
  c.krc_delay = counters_.krc_delay.load();
  c.refused = counters_.refused.load();
  c.gripper_actions = counters_.gripper_actions.load();
  c.last_ipoc = counters_.last_ipoc.load();
  return c;
}

}  // namespace kr210::rsi
