// The drive emulator's SDO server over its object dictionary.
#include "emulator_internal.hpp"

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

void DriveEmulator::handle_sdo(const Frame& frame, Duration now) noexcept {
  if (nmt_ != NmtState::pre_operational && nmt_ != NmtState::operational) {
    return;
  }
  canopen::SdoMessage req;
  const canopen::Status st = canopen::decode_sdo_request(frame, req);
  canopen::SdoMessage resp;
  resp.node = config_.node;
  if (st == canopen::Status::unsupported || st == canopen::Status::bad_command) {
    // The multiplexer is still readable: the frame is 8 bytes here.
    resp = canopen::sdo_abort(config_.node, load_le<std::uint16_t>(frame.data.data() + 1),
                              frame.data[3], SdoAbort::bad_command);
  } else if (st != canopen::Status::ok) {
    return;  // not an SDO frame we can answer
  } else {
    ++counters_.sdo_requests;
    resp.index = req.index;
    resp.sub = req.sub;
    switch (req.kind) {
      case canopen::SdoKind::upload_request: {
        std::uint32_t value = 0;
        std::uint8_t size = 0;
        const SdoAbort a = od_.sdo_read(req.index, req.sub, value, size);
        resp = a == SdoAbort::none ? canopen::SdoMessage{canopen::SdoKind::upload_response,
                                                         config_.node,
                                                         req.index,
                                                         req.sub,
                                                         size,
                                                         value}
                                   : canopen::sdo_abort(config_.node, req.index, req.sub, a);
        break;
      }
      case canopen::SdoKind::download_request: {
        const SdoAbort a = sdo_download(req);
        resp = a == SdoAbort::none ? canopen::SdoMessage{canopen::SdoKind::download_response,
                                                         config_.node,
                                                         req.index,
                                                         req.sub,
                                                         0,
                                                         0}
                                   : canopen::sdo_abort(config_.node, req.index, req.sub, a);
        break;
      }
      case canopen::SdoKind::abort:
      case canopen::SdoKind::upload_response:
      case canopen::SdoKind::download_response:
        return;  // the client gave up: nothing to answer
    }
  }
  if (resp.kind == canopen::SdoKind::abort) {
    ++counters_.sdo_aborts;
  }
  Frame f;
  if (canopen::encode_sdo_response(resp, f) == canopen::Status::ok) {
    send_sdo_response(f, now);
  }
}

}  // namespace kr210::can_backend
