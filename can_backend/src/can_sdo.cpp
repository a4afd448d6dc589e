// CanHardware's SDO client: expedited and segmented transfers (sdo.hpp) through SdoClient over the
// bus socket, with the bounded retries of can.yaml's sdo_attempts. Frames that are not the
// awaited answer (EMCYs, heartbeats, TPDOs) go to handle_frame as during the cycle. Set-up thread.
#include "can_internal.hpp"
#include "kr210/can_backend/error_names.hpp"

#include <stdexcept>

namespace kr210::can_backend {

using canopen::SdoKind;
using canopen::SdoMessage;
using detail::Clock;

class CanHardware::HardwareSdoLink final : public SdoLink {
 public:
  explicit HardwareSdoLink(CanHardware& hw) : hw_(hw), t0_(Clock::now()) {}

  void send(const Frame& frame) override { hw_.send_or_throw(frame, "an SDO request"); }

  std::optional<Frame> receive_sdo(canopen::NodeId node, Clock::time_point deadline) override {
    for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
      if (!hw_.bus_->wait_readable(deadline - now)) {
        continue;
      }
      Frame f;
      std::chrono::nanoseconds stamp{};
      for (RxResult r = hw_.bus_->receive(f, stamp); r != RxResult::none;
           r = hw_.bus_->receive(f, stamp)) {
        if (r == RxResult::failed) {
          throw std::runtime_error("can: receiving on " + hw_.config_.interface +
                                   " failed (errno " + std::to_string(hw_.bus_->last_errno()) +
                                   ")");
        }
        if (r == RxResult::frame && !is_extended(f) && f.id == canopen::cob_sdo_tx(node)) {
          sdo::SdoFrame decoded;
          if (sdo::decode_response(f, decoded) != canopen::Status::ok) {
            ++hw_.stats_.malformed;
            continue;
          }
          return f;
        }
        hw_.handle_frame(f, std::chrono::duration_cast<hal::Duration>(Clock::now() - t0_));
        if (hw_.fault_ == CanFault::bus_off) {
          throw std::runtime_error(std::string("can: ") + hw_.error_message());
        }
      }
    }
    return std::nullopt;
  }

 private:
  CanHardware& hw_;
  Clock::time_point t0_;
};

SdoResult CanHardware::sdo_try(const Node& node, std::uint16_t index, std::uint8_t sub, bool upload,
                               std::span<const std::uint8_t> data) {
  HardwareSdoLink link(*this);
  SdoClientOptions o;
  o.timeout = std::chrono::milliseconds(config_.sdo_timeout_ms);
  o.attempts = sdo_attempts();
  SdoClient client(link, o);
  return upload ? client.try_upload(node.id, index, sub)
                : client.try_download(node.id, index, sub, data);
}

std::string CanHardware::sdo_failure(const Node& node, const char* what, std::uint16_t index,
                                     std::uint8_t sub, const SdoResult& result) const {
  const std::string attempts = std::to_string(result.attempts) + " attempts";
  if (result.abort_code == 0) {
    return "can: " + node_name(node) + " does not answer: no SDO response to the " + what + " of " +
           object_text(index, sub) + " within " + std::to_string(config_.sdo_timeout_ms) + " ms (" +
           attempts +
           "). Check the node id, the bit rate, the wiring and that the drive is powered.";
  }
  return "can: " + node_name(node) + ": SDO " + what + " of " + object_text(index, sub) +
         " aborted with " + names::describe_sdo_abort(result.abort_code) + " (" + attempts + ")";
}

SdoMessage CanHardware::sdo_transfer(const Node& node, const SdoMessage& request) {
  const bool upload = request.kind == SdoKind::upload_request;
  if (!upload && request.kind != SdoKind::download_request) {
    throw std::logic_error("can: sdo_transfer takes a read or a write request");
  }
  std::uint8_t bytes[4];
  for (int i = 0; i < 4; ++i) {
    bytes[i] = static_cast<std::uint8_t>(request.value >> (8 * i));
  }
  const std::size_t size = upload ? 0 : std::min<std::size_t>(request.size, 4);
  const SdoResult r = sdo_try(node, request.index, request.sub, upload, {bytes, size});
  if (!r.ok && r.abort_code == 0) {
    throw std::runtime_error(
        sdo_failure(node, upload ? "read" : "write", request.index, request.sub, r));
  }
  SdoMessage m;
  m.node = node.id;
  m.index = request.index;
  m.sub = request.sub;
  if (!r.ok) {
    m.kind = SdoKind::abort;
    m.value = r.abort_code;
    return m;
  }
  m.kind = upload ? SdoKind::upload_response : SdoKind::download_response;
  if (upload) {
    m.size = static_cast<std::uint8_t>(std::min<std::size_t>(r.data.size(), 4));
    for (std::size_t i = 0; i < m.size; ++i) {
      m.value |= static_cast<std::uint32_t>(r.data[i]) << (8 * i);
    }
  }
  return m;
}

std::vector<std::uint8_t> CanHardware::sdo_read_bytes(const Node& node, std::uint16_t index,
                                                      std::uint8_t sub) {
  SdoResult r = sdo_try(node, index, sub, true, {});
  if (!r.ok) {
    throw std::runtime_error(sdo_failure(node, "read", index, sub, r));
  }
  return std::move(r.data);
}

void CanHardware::sdo_write_bytes(const Node& node, std::uint16_t index, std::uint8_t sub,
                                  std::span<const std::uint8_t> data) {
  const SdoResult r = sdo_try(node, index, sub, false, data);
  if (!r.ok) {
    throw std::runtime_error(sdo_failure(node, "write", index, sub, r));
  }
}

std::uint32_t CanHardware::sdo_read(const Node& node, std::uint16_t index, std::uint8_t sub) {
  const std::vector<std::uint8_t> bytes = sdo_read_bytes(node, index, sub);
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < bytes.size() && i < 4; ++i) {
    v |= static_cast<std::uint32_t>(bytes[i]) << (8 * i);
  }
  return v;
}

void CanHardware::sdo_write(const Node& node, std::uint16_t index, std::uint8_t sub,
                            std::uint8_t size, std::uint32_t value, bool check_readback) {
  using detail::hex;
  using detail::size_mask;
  std::uint8_t bytes[4];
  for (int i = 0; i < 4; ++i) {
    bytes[i] = static_cast<std::uint8_t>(value >> (8 * i));
  }
  std::string failure;
  // A read-back that differs is written again, within the same bound.
  for (int attempt = 0; attempt < sdo_attempts(); ++attempt) {
    const SdoResult w = sdo_try(node, index, sub, false, {bytes, std::min<std::size_t>(size, 4)});
    if (!w.ok) {
      if (w.abort_code == 0) {
        throw std::runtime_error(sdo_failure(node, "write", index, sub, w));
      }
      throw std::runtime_error(sdo_failure(node, "write", index, sub, w) + ", value " +
                               hex(value, 2 * size));
    }
    if (!check_readback) {
      return;
    }
    const SdoResult r = sdo_try(node, index, sub, true, {});
    if (!r.ok) {
      throw std::runtime_error(sdo_failure(node, "read-back", index, sub, r));
    }
    std::uint32_t back = 0;
    for (std::size_t i = 0; i < r.data.size() && i < 4; ++i) {
      back |= static_cast<std::uint32_t>(r.data[i]) << (8 * i);
    }
    back &= size_mask(size);
    if (back == (value & size_mask(size))) {
      return;
    }
    failure = "can: " + node_name(node) + ": " + object_text(index, sub) + " reads back " +
              hex(back, 2 * size) + " after writing " + hex(value, 2 * size) + " (" +
              std::to_string(sdo_attempts()) + " attempts)";
  }
  throw std::runtime_error(failure);
}

}  // namespace kr210::can_backend
