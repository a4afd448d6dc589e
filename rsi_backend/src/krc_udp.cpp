// The emulated KRC on a UDP socket (kr210-krc and the tests): its own CLOCK_MONOTONIC clock.
#include "kr210/rsi_backend/krc_emulator.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <random>
#include <stdexcept>
#include <string>

namespace kr210::rsi {
namespace {

std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until(std::int64_t t) noexcept {
  timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

class Socket {
 public:
  Socket() : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {
    if (fd_ < 0) {
      throw std::runtime_error(std::string("kr210-krc: socket: ") + std::strerror(errno));
    }
  }
  ~Socket() { ::close(fd_); }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  int fd_;
};

}  // namespace

KrcModel run_krc(const KrcRunOptions& options, const std::atomic<bool>& quit) {
  KrcModel model(options.krc);
  Socket sock;
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = 0;
  local.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  sockaddr_in target{};
  target.sin_family = AF_INET;
  target.sin_port = htons(static_cast<std::uint16_t>(options.target_port));
  if (inet_pton(AF_INET, options.target_address.c_str(), &target.sin_addr) != 1) {
    throw std::invalid_argument("kr210-krc: target address '" + options.target_address +
                                "' is not an IPv4 address");
  }
  if (target.sin_addr.s_addr != htonl(INADDR_LOOPBACK)) {
    local.sin_addr.s_addr = htonl(INADDR_ANY);
  }
  if (::bind(sock.fd(), reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0) {
    throw std::runtime_error(std::string("kr210-krc: bind: ") + std::strerror(errno));
  }
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<int> jitter(0, std::max(options.jitter_us, 0));
  const std::int64_t period = static_cast<std::int64_t>(options.krc.cycle_ms) * 1'000'000;
  const std::int64_t t0 = now_ns();
  std::int64_t tick = t0 + period;
  std::array<char, kMaxPacketBytes + 1> buffer{};
  std::uint64_t cycle = 0;
  auto log = [&](const char* dir, std::string_view text) {
    if (options.log != nullptr) {
      std::fprintf(options.log, "%.3f %s %.*s\n", static_cast<double>(now_ns() - t0) * 1e-6, dir,
                   static_cast<int>(text.size()), text.data());
    }
  };
  while (!quit.load(std::memory_order_relaxed)) {
    sleep_until(tick + (options.jitter_us > 0 ? jitter(rng) * 1000LL : 0));
    ++cycle;
    if (options.max_cycles != 0 && cycle > options.max_cycles) {
      model.stop(KrcStop::cycles);
      break;
    }
    if (options.silence_after != 0 && cycle > options.silence_after) {
      model.stop(KrcStop::silence);
      break;
    }
    RobPacket packet;
    if (!model.next_cycle(packet)) {
      break;
    }
    const std::size_t n = write_rob(buffer, packet);
    const std::string_view text(buffer.data(), n);
    const bool lose = options.loss_every != 0 && cycle % options.loss_every == 0;
    if (options.malformed_every != 0 && cycle % options.malformed_every == 0) {
      // A digit of AIPos A1 becomes a letter: the number is refused, the IPOC stays readable.
      const std::size_t at = text.find("<AIPos A1=\"");
      if (at != std::string_view::npos) {
        buffer[at + 11] = 'x';
      }
    }
    const bool duplicate = options.duplicate_every != 0 && cycle % options.duplicate_every == 0;
    model.note_injection(lose, duplicate && !lose,
                         options.malformed_every != 0 && cycle % options.malformed_every == 0);
    if (lose) {
      log("lost", text);
    } else {
      const int copies = duplicate ? 2 : 1;
      for (int c = 0; c < copies; ++c) {
        (void)::sendto(sock.fd(), buffer.data(), n, 0, reinterpret_cast<const sockaddr*>(&target),
                       sizeof target);
        log("tx", text);
      }
    }
    // Replies until the next tick.
    const std::int64_t next = tick + period;
    for (;;) {
      const std::int64_t left = next - now_ns();
      if (left <= 0) {
        break;
      }
      pollfd p{sock.fd(), POLLIN, 0};
      timespec ts{static_cast<time_t>(left / 1'000'000'000),
                  static_cast<long>(left % 1'000'000'000)};
      if (ppoll(&p, 1, &ts, nullptr) <= 0) {
        break;
      }
      const ssize_t got = ::recv(sock.fd(), buffer.data(), buffer.size(), MSG_DONTWAIT);
      if (got < 0) {
        continue;
      }
      const std::string_view reply(buffer.data(), static_cast<std::size_t>(got));
      log("rx", reply);
      model.on_reply(reply);
    }
    // Replies already in the socket when the emulator looks (it runs without a real-time
    // guarantee of its own; a KRC would have taken them in time).
    for (;;) {
      const ssize_t got = ::recv(sock.fd(), buffer.data(), buffer.size(), MSG_DONTWAIT);
      if (got < 0) {
        break;
      }
      const std::string_view reply(buffer.data(), static_cast<std::size_t>(got));
      log("rx", reply);
      model.on_reply(reply);
    }
    tick = next;
    if (model.stopped() != KrcStop::running) {
      break;
    }
  }
  if (options.log != nullptr) {
    std::fflush(options.log);
  }
  return model;
}

}  // namespace kr210::rsi
