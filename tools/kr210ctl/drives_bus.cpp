// DrivesBus: the read-only bus session of `kr210ctl drives scan|status` (drives_bus.hpp).
#include "drives_bus.hpp"

#include <stdexcept>
#include <thread>

namespace kr210::cli {

namespace cb = can_backend;
namespace co = can_backend::canopen;

namespace {
cb::SocketCan open_bus(const config::CanConfig& config) {
  cb::SocketCanOptions o;
  o.interface = config.interface;
  o.fd = config.fd;
  o.require_fd = config.fd;
  auto opened = cb::SocketCan::open(o);
  if (!opened) {
    throw std::runtime_error("drives: " + opened.error);
  }
  return std::move(*opened.socket);
}

cb::SdoClientOptions client_options(const config::CanConfig& config) {
  cb::SdoClientOptions o;
  o.timeout = std::chrono::milliseconds(config.sdo_timeout_ms);
  o.attempts = config.sdo_attempts;
  return o;
}
}  // namespace

DrivesBus::DrivesBus(const config::CanConfig& config)
    : interface_(config.interface),
      bus_(open_bus(config)),
      client_(*this, client_options(config)) {}

void DrivesBus::send(const cb::Frame& frame) {
  // A full interface queue (a burst, a slow adapter) clears within a few frame times.
  for (int tries = 0;; ++tries) {
    const cb::TxResult r = bus_.send(frame);
    if (r == cb::TxResult::ok) {
      return;
    }
    if (r != cb::TxResult::would_block || tries >= 200) {
      throw std::runtime_error("drives: sending on " + interface_ + " failed: " + cb::to_string(r) +
                               " (errno " + std::to_string(bus_.last_errno()) + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

std::optional<cb::Frame> DrivesBus::next_frame(Clock::time_point deadline) {
  for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
    cb::Frame f;
    std::chrono::nanoseconds stamp{};
    const cb::RxResult r = bus_.receive(f, stamp);
    if (r == cb::RxResult::frame) {
      return f;
    }
    if (r == cb::RxResult::failed) {
      throw std::runtime_error("drives: receiving on " + interface_ + " failed (errno " +
                               std::to_string(bus_.last_errno()) + ")");
    }
    if (r == cb::RxResult::none) {
      (void)bus_.wait_readable(deadline - now);
    }
  }
  return std::nullopt;
}

void DrivesBus::note(const cb::Frame& f) {
  if (cb::is_extended(f)) {
    return;
  }
  const co::CobInfo info = co::classify(f.id);
  if (info.node < 1 || info.node > co::kMaxNodeId) {
    return;
  }
  Seen& s = seen_[info.node];
  switch (info.cls) {
    case co::CobClass::heartbeat: {
      co::Heartbeat hb;
      if (co::decode_heartbeat(f, hb) == co::Status::ok) {
        if (hb.state == co::NmtState::boot_up) {
          s.boot_up = true;
          s.nmt = co::NmtState::pre_operational;  // a node enters pre-operational after boot-up
        } else {
          s.heartbeat = true;
          s.nmt = hb.state;
        }
      }
      break;
    }
    case co::CobClass::emcy: {
      co::Emcy e;
      if (co::decode_emcy(f, e) == co::Status::ok) {
        s.emcys.push_back(e);
      }
      break;
    }
    case co::CobClass::sdo_tx: {
      cb::sdo::SdoFrame r;
      if (cb::sdo::decode_response(f, r) == co::Status::ok) {
        s.sdo_answer = true;
      }
      break;
    }
    default:
      break;
  }
}

std::optional<cb::Frame> DrivesBus::receive_sdo(co::NodeId node, Clock::time_point deadline) {
  while (const std::optional<cb::Frame> f = next_frame(deadline)) {
    note(*f);
    if (!cb::is_extended(*f) && f->id == co::cob_sdo_tx(node)) {
      return f;
    }
  }
  return std::nullopt;
}

void DrivesBus::listen_until(Clock::time_point deadline) {
  while (const std::optional<cb::Frame> f = next_frame(deadline)) {
    note(*f);
  }
}

void DrivesBus::probe(const std::vector<int>& nodes, std::chrono::milliseconds answer_within) {
  // Bursts of 8 keep a classical 1 Mbit/s bus under a millisecond of frames at a time and leave
  // room in the interface queue; the answers are taken in between.
  constexpr std::size_t kBurst = 8;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    cb::Frame f;
    if (co::encode_sdo_request(co::sdo_read(static_cast<co::NodeId>(nodes[i]), 0x1000, 0), f) ==
        co::Status::ok) {
      send(f);
    }
    if ((i + 1) % kBurst == 0) {
      listen_until(Clock::now() + std::chrono::milliseconds(2));
    }
  }
  listen_until(Clock::now() + answer_within);
}

}  // namespace kr210::cli
