// The drive emulator's SDO server over its object dictionary.
#include "emulator_internal.hpp"
#include "kr210/can_backend/sdo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace kr210::can_backend {
namespace {
using canopen::NmtState;
using canopen::SdoAbort;
using cia402::State;
using namespace emulator_detail;  // NOLINT: the emulator's shared helpers
}  // namespace

// ---- SDO server --------------------------------------------------------------------------------

SdoAbort DriveEmulator::sdo_download(const canopen::SdoMessage& m) noexcept {
  if (is_pdo_object(m.index)) {
    if (nmt_ == NmtState::operational) {
      return SdoAbort::device_state;  // reconfigure PDOs in pre-operational
    }
    if (is_mapping_object(m.index)) {
      if (m.sub >= 1 && m.sub <= 8 && od_.get(m.index, 0) != 0) {
        return SdoAbort::unsupported_access;  // disable the mapping (sub 0 = 0) first
      }
      if (m.sub == 0) {
        if (m.size != 1) {
          return SdoAbort::length_mismatch;
        }
        if (m.value > 8) {
          return SdoAbort::value_range;
        }
        const bool transmit = m.index >= 0x1A00;
        const std::size_t max_bits = config_.fd ? 8 * kFdMaxLen : 8 * kClassicMaxLen;
        const SdoAbort check =
            od::check_mapping(od_, m.index, static_cast<std::uint8_t>(m.value), transmit, max_bits);
        if (check != SdoAbort::none) {
          return check;
        }
      }
    } else if (m.sub == 2 && m.size == 1 && (m.value < 1 || m.value > 240)) {
      return SdoAbort::value_range;  // only synchronous transmission is emulated
    }
    const SdoAbort a = od_.sdo_write(m.index, m.sub, m.value, m.size);
    if (a == SdoAbort::none) {
      reload_pdos();
    }
    return a;
  }
  if (const SdoAbort c = commissioning_sdo_check(m); c != SdoAbort::none) {
    return c;
  }
  if (m.index == cia402::kObjModesOfOperation && m.sub == 0 && m.size == 1) {
    const auto mode = static_cast<std::int8_t>(m.value);
    const std::uint32_t supported = od_.get(cia402::kObjSupportedModes, 0);
    if (mode < 1 || mode > 32 || (supported & (1u << (mode - 1))) == 0) {
      return SdoAbort::value_range;
    }
  }
  if (m.index == 0x1003 && m.sub == 0 && m.size == 1) {
    if (m.value != 0) {
      return SdoAbort::value_range;  // CiA 301: only 0 (clear the history) may be written
    }
    for (std::uint8_t sub = 1; sub <= od::kErrorHistory; ++sub) {
      (void)od_.set(0x1003, sub, 0);
    }
  }
  const SdoAbort a = od_.sdo_write(m.index, m.sub, m.value, m.size);
  if (a != SdoAbort::none) {
    return a;
  }
  if (m.index == 0x1016) {
    watchdog_armed_ = false;  // a new consumer entry waits for the first heartbeat again
    watchdog_tripped_ = false;
  }
  if (m.index == cia402::kObjControlword && m.sub == 0) {
    apply_controlword(static_cast<std::uint16_t>(m.value));
  } else if (m.index == cia402::kObjTargetPosition && m.sub == 0 &&
             state_ == State::operation_enabled) {
    target_ = static_cast<double>(static_cast<std::int32_t>(m.value));
  }
  update_objects();
  return SdoAbort::none;
}

void DriveEmulator::send_sdo(const sdo::SdoFrame& response, Duration now) noexcept {
  if (response.command == sdo::Command::abort) {
    ++counters_.sdo_aborts;
  }
  Frame f;
  if (sdo::encode_response(response, f) == canopen::Status::ok) {
    send_sdo_response(f, now);
  }
}

void DriveEmulator::sdo_abort_reply(std::uint16_t index, std::uint8_t sub, SdoAbort code,
                                    Duration now) noexcept {
  sdo_server_.active = false;
  sdo::SdoFrame a;
  a.command = sdo::Command::abort;
  a.node = config_.node;
  a.index = index;
  a.sub = sub;
  a.abort_code = static_cast<std::uint32_t>(code);
  send_sdo(a, now);
}

SdoAbort DriveEmulator::sdo_download_bytes(std::uint16_t index, std::uint8_t sub,
                                           std::span<const std::uint8_t> data) noexcept {
  if (od_.find_string(index, sub) != nullptr || data.empty() || data.size() > 4) {
    return od_.sdo_write_bytes(index, sub, data);
  }
  // A numeric object (also when a client sent it segmented): the checks of an expedited write.
  canopen::SdoMessage m;
  m.kind = canopen::SdoKind::download_request;
  m.node = config_.node;
  m.index = index;
  m.sub = sub;
  m.size = static_cast<std::uint8_t>(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) {
    m.value |= static_cast<std::uint32_t>(data[i]) << (8 * i);
  }
  return sdo_download(m);
}

void DriveEmulator::handle_sdo(const Frame& frame, Duration now) noexcept {
  if (nmt_ != NmtState::pre_operational && nmt_ != NmtState::operational) {
    return;
  }
  sdo::SdoFrame req;
  const canopen::Status st = sdo::decode_request(frame, req);
  if (st == canopen::Status::unsupported || st == canopen::Status::bad_command) {
    // Block transfer or an unknown command: the multiplexer is still readable (8 bytes here).
    ++counters_.sdo_requests;
    sdo_abort_reply(load_le<std::uint16_t>(frame.data.data() + 1), frame.data[3],
                    SdoAbort::bad_command, now);
    return;
  }
  if (st != canopen::Status::ok) {
    return;  // not an SDO frame we can answer
  }
  SdoServerTransfer& t = sdo_server_;
  sdo::SdoFrame resp;
  resp.node = config_.node;
  switch (req.command) {
    case sdo::Command::initiate_upload: {
      ++counters_.sdo_requests;
      t.active = false;  // a new initiate ends any transfer in progress (CiA 301)
      std::size_t length = 0;
      const SdoAbort a = od_.sdo_read_bytes(req.index, req.sub, t.data, length);
      if (a != SdoAbort::none) {
        sdo_abort_reply(req.index, req.sub, a, now);
        return;
      }
      resp.command = sdo::Command::initiate_upload_response;
      resp.index = req.index;
      resp.sub = req.sub;
      resp.size_indicated = true;
      resp.size = static_cast<std::uint32_t>(length);
      if (length >= 1 && length <= sdo::kExpeditedBytes) {
        resp.expedited = true;
        resp.length = static_cast<std::uint8_t>(length);
        std::copy_n(t.data.begin(), length, resp.data.begin());
      } else {
        // Segmented: the value is taken now, so the segments are consistent.
        t.active = true;
        t.upload = true;
        t.index = req.index;
        t.sub = req.sub;
        t.toggle = false;
        t.size = length;
        t.offset = 0;
      }
      send_sdo(resp, now);
      return;
    }
    case sdo::Command::initiate_download: {
      ++counters_.sdo_requests;
      t.active = false;
      if (req.expedited) {
        const SdoAbort a = sdo_download_bytes(
            req.index, req.sub, std::span<const std::uint8_t>(req.data.data(), req.length));
        if (a != SdoAbort::none) {
          sdo_abort_reply(req.index, req.sub, a, now);
          return;
        }
      } else {
        // Refuse what cannot fit before any segment comes; the object's own checks come at the
        // end, on the whole value.
        const od::StringEntry* str = od_.find_string(req.index, req.sub);
        const od::Entry* num = od_.find(req.index, req.sub);
        SdoAbort a = SdoAbort::none;
        if (str == nullptr && num == nullptr) {
          a = od_.has_index(req.index) ? SdoAbort::no_subindex : SdoAbort::no_object;
        } else if ((str != nullptr &&
                    (str->access == od::Access::ro || str->access == od::Access::const_)) ||
                   (num != nullptr &&
                    (num->access == od::Access::ro || num->access == od::Access::const_))) {
          a = SdoAbort::read_only;
        } else if (req.size_indicated && req.size > od::kMaxStringBytes) {
          a = SdoAbort::length_too_high;
        }
        if (a != SdoAbort::none) {
          sdo_abort_reply(req.index, req.sub, a, now);
          return;
        }
        t = SdoServerTransfer{};
        t.active = true;
        t.upload = false;
        t.index = req.index;
        t.sub = req.sub;
        t.size = req.size_indicated ? req.size : 0;
        t.size_indicated = req.size_indicated;
      }
      resp.command = sdo::Command::initiate_download_response;
      resp.index = req.index;
      resp.sub = req.sub;
      send_sdo(resp, now);
      return;
    }
    case sdo::Command::upload_segment_request: {
      ++counters_.sdo_requests;
      if (!t.active || !t.upload) {
        sdo_abort_reply(t.index, t.sub, SdoAbort::bad_command, now);
        return;
      }
      if (req.toggle != t.toggle) {
        sdo_abort_reply(t.index, t.sub, SdoAbort::toggle_bit, now);
        return;
      }
      resp.command = sdo::Command::upload_segment;
      resp.toggle = t.toggle;
      const std::size_t n = std::min(sdo::kSegmentBytes, t.size - t.offset);
      resp.length = static_cast<std::uint8_t>(n);
      std::copy_n(t.data.begin() + static_cast<std::ptrdiff_t>(t.offset), n, resp.data.begin());
      t.offset += n;
      resp.last = t.offset >= t.size;
      t.toggle = !t.toggle;
      if (resp.last) {
        t.active = false;
      }
      send_sdo(resp, now);
      return;
    }
    case sdo::Command::download_segment: {
      ++counters_.sdo_requests;
      if (!t.active || t.upload) {
        sdo_abort_reply(t.index, t.sub, SdoAbort::bad_command, now);
        return;
      }
      if (req.toggle != t.toggle) {
        sdo_abort_reply(t.index, t.sub, SdoAbort::toggle_bit, now);
        return;
      }
      if (t.offset + req.length > t.data.size()) {
        sdo_abort_reply(t.index, t.sub, SdoAbort::length_too_high, now);
        return;
      }
      std::copy_n(req.data.begin(), req.length,
                  t.data.begin() + static_cast<std::ptrdiff_t>(t.offset));
      t.offset += req.length;
      if (req.last) {
        if (t.size_indicated && t.offset != t.size) {
          sdo_abort_reply(t.index, t.sub, SdoAbort::length_mismatch, now);
          return;
        }
        const SdoAbort a = sdo_download_bytes(
            t.index, t.sub, std::span<const std::uint8_t>(t.data.data(), t.offset));
        if (a != SdoAbort::none) {
          sdo_abort_reply(t.index, t.sub, a, now);
          return;
        }
        t.active = false;
      }
      resp.command = sdo::Command::download_segment_response;
      resp.toggle = t.toggle;
      t.toggle = !t.toggle;
      send_sdo(resp, now);
      return;
    }
    case sdo::Command::abort:
      t.active = false;  // the client gave up: nothing to answer
      return;
    default:
      return;  // a server command on the request COB-ID: not ours to answer
  }
}

}  // namespace kr210::can_backend
