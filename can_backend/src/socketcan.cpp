// The only file of kr210ctl that talks to the kernel's SocketCAN: everything else works on Frame.
#include "kr210/can_backend/socketcan.hpp"

// <net/if.h> before the linux/ headers: it makes them skip their own struct ifreq.
#include <net/if.h>
#include <net/if_arp.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <utility>

namespace kr210::can_backend {

namespace {

static_assert(bus_error_class::kTxTimeout == CAN_ERR_TX_TIMEOUT);
static_assert(bus_error_class::kLostArbitration == CAN_ERR_LOSTARB);
static_assert(bus_error_class::kController == CAN_ERR_CRTL);
static_assert(bus_error_class::kProtocol == CAN_ERR_PROT);
static_assert(bus_error_class::kTransceiver == CAN_ERR_TRX);
static_assert(bus_error_class::kNoAck == CAN_ERR_ACK);
static_assert(bus_error_class::kBusOff == CAN_ERR_BUSOFF);
static_assert(bus_error_class::kBusError == CAN_ERR_BUSERROR);
static_assert(bus_error_class::kRestarted == CAN_ERR_RESTARTED);
static_assert(sizeof(can_frame) == CAN_MTU && sizeof(canfd_frame) == CANFD_MTU);

std::string errno_text(int err) {
  return std::string(std::strerror(err)) + " (errno " + std::to_string(err) + ")";
}

/// Closes the descriptor on every early return of open().
struct FdGuard {
  int fd;
  ~FdGuard() {
    if (fd >= 0) {
      ::close(fd);
    }
  }
  int release() { return std::exchange(fd, -1); }
};

std::chrono::nanoseconds realtime_now() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return std::chrono::seconds(ts.tv_sec) + std::chrono::nanoseconds(ts.tv_nsec);
}

}  // namespace

const char* to_string(TxResult r) noexcept {
  switch (r) {
    case TxResult::ok:
      return "ok";
    case TxResult::would_block:
      return "would_block";
    case TxResult::invalid:
      return "invalid";
    case TxResult::failed:
      return "failed";
  }
  return "unknown";
}

const char* to_string(RxResult r) noexcept {
  switch (r) {
    case RxResult::frame:
      return "frame";
    case RxResult::error_frame:
      return "error_frame";
    case RxResult::none:
      return "none";
    case RxResult::failed:
      return "failed";
  }
  return "unknown";
}

BusError decode_bus_error(const Frame& f) noexcept {
  BusError e;
  if (!is_error(f)) {
    return e;
  }
  const std::uint32_t cls = f.id;
  const std::uint8_t ctrl = f.len > 1 ? f.data[1] : 0;
  e.bus_off = (cls & CAN_ERR_BUSOFF) != 0;
  e.controller_problem = (cls & CAN_ERR_CRTL) != 0;
  if (e.controller_problem) {
    e.error_passive = (ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    e.error_warning = (ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0;
    e.rx_overflow = (ctrl & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) != 0;
    e.back_to_error_active = (ctrl & CAN_ERR_CRTL_ACTIVE) != 0;
  }
  e.tx_timeout = (cls & CAN_ERR_TX_TIMEOUT) != 0;
  e.lost_arbitration = (cls & CAN_ERR_LOSTARB) != 0;
  e.protocol_violation = (cls & CAN_ERR_PROT) != 0;
  e.no_ack = (cls & CAN_ERR_ACK) != 0;
  e.bus_error = (cls & CAN_ERR_BUSERROR) != 0;
  e.restarted = (cls & CAN_ERR_RESTARTED) != 0;
  return e;
}

const char* describe_bus_error(const Frame& f) noexcept {
  const BusError e = decode_bus_error(f);
  if (e.bus_off)
    return "bus-off";
  if (e.error_passive)
    return "error-passive";
  if (e.rx_overflow)
    return "controller buffer overflow";
  if (e.tx_timeout)
    return "transmit timeout";
  if (e.no_ack)
    return "no acknowledge (no other node on the bus?)";
  if (e.protocol_violation)
    return "protocol violation";
  if (e.error_warning)
    return "error-warning level";
  if (e.controller_problem)
    return "controller problem";
  if (e.lost_arbitration)
    return "lost arbitration";
  if (e.bus_error)
    return "bus error";
  if (e.restarted)
    return "controller restarted";
  return is_error(f) ? "unspecified bus error" : "no error";
}

SocketCan::Opened SocketCan::open(const SocketCanOptions& options) {
  Opened result;
  const std::string& name = options.interface;
  const std::string where = "CAN interface '" + name + "': ";
  if (name.empty() || name.size() >= IFNAMSIZ) {
    result.error = where + "the name must have 1.." + std::to_string(IFNAMSIZ - 1) + " characters";
    return result;
  }

  FdGuard guard{::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW)};
  if (guard.fd < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT) {
      result.error = where +
                     "this kernel has no SocketCAN (AF_CAN is not supported). Load the "
                     "can and can-raw modules, or run in the guest: tools/vcan-vm -- CMD";
    } else if (err == EPROTONOSUPPORT) {
      result.error = where + "this kernel has AF_CAN but no raw CAN protocol (load can-raw)";
    } else {
      result.error = where + "socket(PF_CAN, SOCK_RAW) failed: " + errno_text(err);
    }
    return result;
  }

  ifreq ifr{};
  std::memcpy(ifr.ifr_name, name.c_str(), name.size() + 1);
  if (::ioctl(guard.fd, SIOCGIFINDEX, &ifr) < 0) {
    const int err = errno;
    result.error =
        where + (err == ENODEV ? "no such interface (create a virtual one with: ip link add "
                                 "dev " +
                                     name + " type vcan && ip link set " + name + " mtu 72 up)"
                               : "SIOCGIFINDEX failed: " + errno_text(err));
    return result;
  }
  const int index = ifr.ifr_ifindex;

  if (::ioctl(guard.fd, SIOCGIFHWADDR, &ifr) == 0 && ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    result.error =
        where + "not a CAN interface (link type " + std::to_string(ifr.ifr_hwaddr.sa_family) + ")";
    return result;
  }
  if (::ioctl(guard.fd, SIOCGIFFLAGS, &ifr) < 0) {
    result.error = where + "SIOCGIFFLAGS failed: " + errno_text(errno);
    return result;
  }
  if ((ifr.ifr_flags & IFF_UP) == 0) {
    result.error = where + "the interface is down (ip link set " + name + " up)";
    return result;
  }
  if (::ioctl(guard.fd, SIOCGIFMTU, &ifr) < 0) {
    result.error = where + "SIOCGIFMTU failed: " + errno_text(errno);
    return result;
  }
  const int mtu = ifr.ifr_mtu;

  bool fd_enabled = false;
  if (options.fd && mtu == static_cast<int>(CANFD_MTU)) {
    const int on = 1;
    if (::setsockopt(guard.fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) < 0) {
      result.error = where + "CAN_RAW_FD_FRAMES failed: " + errno_text(errno);
      return result;
    }
    fd_enabled = true;
  }
  if (options.require_fd && !fd_enabled) {
    result.error = where + "CAN FD is required but the interface's MTU is " + std::to_string(mtu) +
                   " (CAN FD needs mtu 72: ip link set " + name + " mtu 72)";
    return result;
  }

  std::vector<can_filter> filters;
  filters.reserve(options.filters.size());
  for (const CanFilter& f : options.filters) {
    can_filter k{};
    if (f.extended) {
      k.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
      k.can_mask = (f.mask & CAN_EFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    } else {
      // EFF in the mask: an 11-bit filter never matches a 29-bit frame with the same low bits.
      k.can_id = f.id & CAN_SFF_MASK;
      k.can_mask = (f.mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    filters.push_back(k);
  }
  // An empty filter list means "everything"; the kernel's default already is that.
  if (!filters.empty() &&
      ::setsockopt(guard.fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(filters.size() * sizeof(can_filter))) < 0) {
    result.error = where + "CAN_RAW_FILTER failed: " + errno_text(errno);
    return result;
  }

  const can_err_mask_t err_mask = options.error_frames ? CAN_ERR_MASK : 0;
  if (::setsockopt(guard.fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) < 0) {
    result.error = where + "CAN_RAW_ERR_FILTER failed: " + errno_text(errno);
    return result;
  }
  const int on = 1;
  if (::setsockopt(guard.fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) < 0) {
    result.error = where + "SO_TIMESTAMPNS failed: " + errno_text(errno);
    return result;
  }
  if (::setsockopt(guard.fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) < 0) {
    result.error = where + "SO_RXQ_OVFL failed: " + errno_text(errno);
    return result;
  }
  if (options.receive_buffer_bytes > 0 &&
      ::setsockopt(guard.fd, SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes,
                   sizeof(options.receive_buffer_bytes)) < 0) {
    result.error = where + "SO_RCVBUF failed: " + errno_text(errno);
    return result;
  }

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = index;
  if (::bind(guard.fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) < 0) {
    result.error = where + "bind failed: " + errno_text(errno);
    return result;
  }

  result.socket.emplace(SocketCan(guard.release(), name, mtu, fd_enabled));
  return result;
}

SocketCan::SocketCan(int fd, std::string interface, int mtu, bool fd_enabled) noexcept
    : fd_(fd), interface_(std::move(interface)), mtu_(mtu), fd_enabled_(fd_enabled) {}

SocketCan::SocketCan(SocketCan&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      interface_(std::move(other.interface_)),
      mtu_(other.mtu_),
      fd_enabled_(other.fd_enabled_),
      kernel_drops_(other.kernel_drops_),
      sent_(other.sent_.load()),
      received_(other.received_.load()),
      rx_errors_(other.rx_errors_.load()),
      tx_errors_(other.tx_errors_.load()),
      rx_dropped_(other.rx_dropped_.load()),
      tx_dropped_(other.tx_dropped_.load()),
      last_errno_(other.last_errno_.load()) {}

SocketCan& SocketCan::operator=(SocketCan&& other) noexcept {
  if (this != &other) {
    close_();
    fd_ = std::exchange(other.fd_, -1);
    interface_ = std::move(other.interface_);
    mtu_ = other.mtu_;
    fd_enabled_ = other.fd_enabled_;
    kernel_drops_ = other.kernel_drops_;
    sent_ = other.sent_.load();
    received_ = other.received_.load();
    rx_errors_ = other.rx_errors_.load();
    tx_errors_ = other.tx_errors_.load();
    rx_dropped_ = other.rx_dropped_.load();
    tx_dropped_ = other.tx_dropped_.load();
    last_errno_ = other.last_errno_.load();
  }
  return *this;
}

SocketCan::~SocketCan() {
  close_();
}

void SocketCan::close_() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

TxResult SocketCan::send(const Frame& frame) noexcept {
  if (fd_ < 0 || !is_valid(frame) || (is_fd(frame) && !fd_enabled_)) {
    return TxResult::invalid;
  }
  canfd_frame k{};
  k.can_id =
      frame.id | (is_extended(frame) ? CAN_EFF_FLAG : 0u) | (is_rtr(frame) ? CAN_RTR_FLAG : 0u);
  k.len = frame.len;
  std::size_t size = CAN_MTU;
  if (is_fd(frame)) {
    size = CANFD_MTU;
    k.flags =
        static_cast<std::uint8_t>(CANFD_FDF | ((frame.flags & kFlagBrs) != 0 ? CANFD_BRS : 0) |
                                  ((frame.flags & kFlagEsi) != 0 ? CANFD_ESI : 0));
  }
  std::memcpy(k.data, frame.data.data(), frame.len);
  const ssize_t n = ::send(fd_, &k, size, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(size)) {
    sent_.fetch_add(1, std::memory_order_relaxed);
    return TxResult::ok;
  }
  const int err = n < 0 ? errno : EMSGSIZE;
  last_errno_.store(err, std::memory_order_relaxed);
  if (err == EAGAIN || err == EWOULDBLOCK || err == ENOBUFS) {
    tx_dropped_.fetch_add(1, std::memory_order_relaxed);
    return TxResult::would_block;
  }
  tx_errors_.fetch_add(1, std::memory_order_relaxed);
  return TxResult::failed;
}

TxResult SocketCan::inject_error_frame(std::uint32_t error_class,
                                       const std::array<std::uint8_t, 8>& data) noexcept {
  if (fd_ < 0 || (error_class & ~CAN_ERR_MASK) != 0) {
    return TxResult::invalid;
  }
  can_frame k{};
  k.can_id = error_class | CAN_ERR_FLAG;
  k.len = CAN_ERR_DLC;
  std::memcpy(k.data, data.data(), data.size());
  const ssize_t n = ::send(fd_, &k, CAN_MTU, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(CAN_MTU)) {
    sent_.fetch_add(1, std::memory_order_relaxed);
    return TxResult::ok;
  }
  last_errno_.store(n < 0 ? errno : EMSGSIZE, std::memory_order_relaxed);
  tx_errors_.fetch_add(1, std::memory_order_relaxed);
  return TxResult::failed;
}

RxResult SocketCan::receive(Frame& frame, std::chrono::nanoseconds& stamp) noexcept {
  if (fd_ < 0) {
    return RxResult::failed;
  }
  canfd_frame k{};
  iovec iov{&k, sizeof(k)};
  // Room for SCM_TIMESTAMPNS and SO_RXQ_OVFL, on the stack.
  alignas(cmsghdr)
      std::uint8_t control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
  for (;;) {
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      const int err = errno;
      if (err == EAGAIN || err == EWOULDBLOCK) {
        return RxResult::none;
      }
      if (err == EINTR) {
        continue;
      }
      last_errno_.store(err, std::memory_order_relaxed);
      rx_errors_.fetch_add(1, std::memory_order_relaxed);
      return RxResult::failed;
    }

    bool stamped = false;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) {
        continue;
      }
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
        stamp = std::chrono::seconds(ts.tv_sec) + std::chrono::nanoseconds(ts.tv_nsec);
        stamped = true;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        // The kernel's running count of frames this socket lost to a full receive queue.
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
        rx_dropped_.fetch_add(static_cast<std::uint32_t>(drops - kernel_drops_),
                              std::memory_order_relaxed);
        kernel_drops_ = drops;
      }
    }
    if (!stamped) {
      stamp = realtime_now();
    }

    const bool fd_frame = n == static_cast<ssize_t>(CANFD_MTU);
    if ((!fd_frame && n != static_cast<ssize_t>(CAN_MTU)) ||
        k.len > (fd_frame ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) {
      // Not a frame we can read: count it and look at the next one.
      rx_dropped_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }

    frame.len = k.len;
    frame.flags = 0;
    std::memcpy(frame.data.data(), k.data, k.len);
    std::memset(frame.data.data() + k.len, 0, frame.data.size() - k.len);
    if ((k.can_id & CAN_ERR_FLAG) != 0) {
      frame.id = k.can_id & CAN_ERR_MASK;
      frame.flags = kFlagErr;
      rx_errors_.fetch_add(1, std::memory_order_relaxed);
      return RxResult::error_frame;
    }
    if ((k.can_id & CAN_EFF_FLAG) != 0) {
      frame.id = k.can_id & CAN_EFF_MASK;
      frame.flags |= kFlagExt;
    } else {
      frame.id = k.can_id & CAN_SFF_MASK;
    }
    if (fd_frame) {
      frame.flags |= kFlagFd;
      if ((k.flags & CANFD_BRS) != 0)
        frame.flags |= kFlagBrs;
      if ((k.flags & CANFD_ESI) != 0)
        frame.flags |= kFlagEsi;
    } else if ((k.can_id & CAN_RTR_FLAG) != 0) {
      frame.flags |= kFlagRtr;
    }
    received_.fetch_add(1, std::memory_order_relaxed);
    return RxResult::frame;
  }
}

bool SocketCan::wait_readable(std::chrono::nanoseconds timeout) const noexcept {
  if (fd_ < 0) {
    return false;
  }
  pollfd p{fd_, POLLIN, 0};
  timespec ts{};
  const auto ns = timeout.count() < 0 ? 0 : timeout.count();
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  for (;;) {
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r < 0 && errno == EINTR) {
      continue;  // a signal: poll again (the remaining time is not tracked; set-up code only)
    }
    return r > 0 && (p.revents & POLLIN) != 0;
  }
}

SocketCanCounters SocketCan::counters() const noexcept {
  SocketCanCounters c;
  c.sent = sent_.load(std::memory_order_relaxed);
  c.received = received_.load(std::memory_order_relaxed);
  c.errors =
      rx_errors_.load(std::memory_order_relaxed) + tx_errors_.load(std::memory_order_relaxed);
  c.dropped =
      rx_dropped_.load(std::memory_order_relaxed) + tx_dropped_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace kr210::can_backend
