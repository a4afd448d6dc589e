// Expedited and segmented SDO (CiA 301 7.2.4.3): the frame codec of both directions and the
// client's transfer state machine. Pure functions over Frame: no allocation, no clock.
#include "kr210/can_backend/sdo.hpp"

#include <algorithm>
#include <cstring>

namespace kr210::can_backend::sdo {
namespace {

constexpr std::uint8_t kLen = 8;
constexpr int kCsShift = 5;
// Client command specifiers (ccs) and server command specifiers (scs).
constexpr std::uint8_t kCcsDownloadSegment = 0;
constexpr std::uint8_t kCcsInitiateDownload = 1;
constexpr std::uint8_t kCcsInitiateUpload = 2;
constexpr std::uint8_t kCcsUploadSegment = 3;
constexpr std::uint8_t kScsUploadSegment = 0;
constexpr std::uint8_t kScsDownloadSegment = 1;
constexpr std::uint8_t kScsInitiateUpload = 2;
constexpr std::uint8_t kScsInitiateDownload = 3;
constexpr std::uint8_t kCsAbort = 4;
constexpr std::uint8_t kCsBlockA = 5;
constexpr std::uint8_t kCsBlockB = 6;
constexpr std::uint8_t kBitToggle = 0x10;
constexpr std::uint8_t kBitExpedited = 0x02;
constexpr std::uint8_t kBitSize = 0x01;
constexpr std::uint8_t kBitLast = 0x01;

[[nodiscard]] bool valid_node(NodeId node) noexcept {
  return node >= 1 && node <= canopen::kMaxNodeId;
}

void start(Frame& out, std::uint32_t id) noexcept {
  out.id = id;
  out.len = kLen;
  out.flags = 0;
  out.data.fill(0);
}

void put_mux(Frame& out, const SdoFrame& in) noexcept {
  store_le<std::uint16_t>(out.data.data() + 1, in.index);
  out.data[3] = in.sub;
}

// The initiate frame of a download request or an upload response (same layout).
[[nodiscard]] Status put_initiate(std::uint8_t cs, const SdoFrame& in, Frame& out) noexcept {
  if (in.expedited) {
    if (in.length < 1 || in.length > kExpeditedBytes) {
      return Status::wrong_length;
    }
    const auto unused = static_cast<std::uint8_t>(kExpeditedBytes - in.length);
    out.data[0] =
        static_cast<std::uint8_t>((cs << kCsShift) | (unused << 2) | kBitExpedited | kBitSize);
    std::memcpy(out.data.data() + 4, in.data.data(), in.length);
  } else {
    out.data[0] = static_cast<std::uint8_t>((cs << kCsShift) | (in.size_indicated ? kBitSize : 0));
    if (in.size_indicated) {
      store_le<std::uint32_t>(out.data.data() + 4, in.size);
    }
  }
  put_mux(out, in);
  return Status::ok;
}

[[nodiscard]] Status put_segment(std::uint8_t cs, const SdoFrame& in, Frame& out) noexcept {
  if (in.length > kSegmentBytes) {
    return Status::wrong_length;
  }
  const auto unused = static_cast<std::uint8_t>(kSegmentBytes - in.length);
  out.data[0] = static_cast<std::uint8_t>((cs << kCsShift) | (in.toggle ? kBitToggle : 0) |
                                          (unused << 1) | (in.last ? kBitLast : 0));
  std::memcpy(out.data.data() + 1, in.data.data(), in.length);
  return Status::ok;
}

void get_initiate(const Frame& in, SdoFrame& out) noexcept {
  const std::uint8_t cmd = in.data[0];
  out.expedited = (cmd & kBitExpedited) != 0;
  out.size_indicated = (cmd & kBitSize) != 0;
  if (out.expedited) {
    // Without the size bit all 4 bytes count (CiA 301: "unspecified number of bytes").
    const std::uint8_t unused = out.size_indicated ? ((cmd >> 2) & 0x03) : 0;
    out.length = static_cast<std::uint8_t>(kExpeditedBytes - unused);
    out.size = out.length;
    std::memcpy(out.data.data(), in.data.data() + 4, out.length);
  } else if (out.size_indicated) {
    out.size = load_le<std::uint32_t>(in.data.data() + 4);
  }
}

void get_segment(const Frame& in, SdoFrame& out) noexcept {
  const std::uint8_t cmd = in.data[0];
  out.toggle = (cmd & kBitToggle) != 0;
  out.last = (cmd & kBitLast) != 0;
  out.length = static_cast<std::uint8_t>(kSegmentBytes - ((cmd >> 1) & 0x07));
  std::memcpy(out.data.data(), in.data.data() + 1, out.length);
}

[[nodiscard]] Status decode_common(const Frame& in, std::uint32_t base, SdoFrame& out) noexcept {
  if (!is_valid(in) || is_rtr(in) || is_extended(in)) {
    return Status::not_data_frame;
  }
  if (in.id <= base || in.id > base + canopen::kMaxNodeId) {
    return Status::wrong_cob_id;
  }
  if (is_fd(in) || in.len != kLen) {
    return Status::wrong_length;
  }
  out = SdoFrame{};
  out.node = static_cast<NodeId>(in.id - base);
  out.index = load_le<std::uint16_t>(in.data.data() + 1);
  out.sub = in.data[3];
  return Status::ok;
}

}  // namespace

Status decode_request(const Frame& in, SdoFrame& out) noexcept {
  SdoFrame f;
  if (const Status st = decode_common(in, canopen::kCobSdoRxBase, f); st != Status::ok) {
    return st;
  }
  switch (static_cast<std::uint8_t>(in.data[0] >> kCsShift)) {
    case kCcsInitiateUpload:
      f.command = Command::initiate_upload;
      break;
    case kCcsInitiateDownload:
      f.command = Command::initiate_download;
      get_initiate(in, f);
      break;
    case kCcsUploadSegment:
      f.command = Command::upload_segment_request;
      f.toggle = (in.data[0] & kBitToggle) != 0;
      break;
    case kCcsDownloadSegment:
      f.command = Command::download_segment;
      get_segment(in, f);
      break;
    case kCsAbort:
      f.command = Command::abort;
      f.abort_code = load_le<std::uint32_t>(in.data.data() + 4);
      break;
    case kCsBlockA:
    case kCsBlockB:
      return Status::unsupported;
    default:
      return Status::bad_command;
  }
  out = f;
  return Status::ok;
}

Status decode_response(const Frame& in, SdoFrame& out) noexcept {
  SdoFrame f;
  if (const Status st = decode_common(in, canopen::kCobSdoTxBase, f); st != Status::ok) {
    return st;
  }
  switch (static_cast<std::uint8_t>(in.data[0] >> kCsShift)) {
    case kScsInitiateUpload:
      f.command = Command::initiate_upload_response;
      get_initiate(in, f);
      break;
    case kScsInitiateDownload:
      f.command = Command::initiate_download_response;
      break;
    case kScsUploadSegment:
      f.command = Command::upload_segment;
      get_segment(in, f);
      break;
    case kScsDownloadSegment:
      f.command = Command::download_segment_response;
      f.toggle = (in.data[0] & kBitToggle) != 0;
      break;
    case kCsAbort:
      f.command = Command::abort;
      f.abort_code = load_le<std::uint32_t>(in.data.data() + 4);
      break;
    case kCsBlockA:
    case kCsBlockB:
      return Status::unsupported;
    default:
      return Status::bad_command;
  }
  out = f;
  return Status::ok;
}

Status encode_request(const SdoFrame& in, Frame& out) noexcept {
  if (!valid_node(in.node)) {
    return Status::bad_node;
  }
  Frame f;
  start(f, canopen::cob_sdo_rx(in.node));
  Status st = Status::ok;
  switch (in.command) {
    case Command::initiate_upload:
      f.data[0] = kCcsInitiateUpload << kCsShift;
      put_mux(f, in);
      break;
    case Command::initiate_download:
      st = put_initiate(kCcsInitiateDownload, in, f);
      break;
    case Command::upload_segment_request:
      f.data[0] =
          static_cast<std::uint8_t>((kCcsUploadSegment << kCsShift) | (in.toggle ? kBitToggle : 0));
      break;
    case Command::download_segment:
      st = put_segment(kCcsDownloadSegment, in, f);
      break;
    case Command::abort:
      f.data[0] = kCsAbort << kCsShift;
      put_mux(f, in);
      store_le<std::uint32_t>(f.data.data() + 4, in.abort_code);
      break;
    default:
      return Status::bad_command;  // a server command
  }
  if (st == Status::ok) {
    out = f;
  }
  return st;
}

Status encode_response(const SdoFrame& in, Frame& out) noexcept {
  if (!valid_node(in.node)) {
    return Status::bad_node;
  }
  Frame f;
  start(f, canopen::cob_sdo_tx(in.node));
  Status st = Status::ok;
  switch (in.command) {
    case Command::initiate_upload_response:
      st = put_initiate(kScsInitiateUpload, in, f);
      break;
    case Command::initiate_download_response:
      f.data[0] = kScsInitiateDownload << kCsShift;
      put_mux(f, in);
      break;
    case Command::upload_segment:
      st = put_segment(kScsUploadSegment, in, f);
      break;
    case Command::download_segment_response:
      f.data[0] = static_cast<std::uint8_t>((kScsDownloadSegment << kCsShift) |
                                            (in.toggle ? kBitToggle : 0));
      break;
    case Command::abort:
      f.data[0] = kCsAbort << kCsShift;
      put_mux(f, in);
      store_le<std::uint32_t>(f.data.data() + 4, in.abort_code);
      break;
    default:
      return Status::bad_command;  // a client command
  }
  if (st == Status::ok) {
    out = f;
  }
  return st;
}

Frame abort_frame(NodeId node, std::uint16_t index, std::uint8_t sub, std::uint32_t code,
                  bool request) noexcept {
  SdoFrame a;
  a.command = Command::abort;
  a.node = node;
  a.index = index;
  a.sub = sub;
  a.abort_code = code;
  Frame f;
  if ((request ? encode_request(a, f) : encode_response(a, f)) != Status::ok) {
    f = Frame{};
  }
  return f;
}

// ---- Client transfer ---------------------------------------------------------------------------

ClientTransfer ClientTransfer::upload(NodeId node, std::uint16_t index, std::uint8_t sub,
                                      std::span<std::uint8_t> buffer) noexcept {
  ClientTransfer t;
  t.node_ = node;
  t.index_ = index;
  t.sub_ = sub;
  t.upload_ = true;
  t.in_ = buffer;
  return t;
}

ClientTransfer ClientTransfer::download(NodeId node, std::uint16_t index, std::uint8_t sub,
                                        std::span<const std::uint8_t> data) noexcept {
  ClientTransfer t;
  t.node_ = node;
  t.index_ = index;
  t.sub_ = sub;
  t.upload_ = false;
  t.out_ = data;
  t.segmented_ = data.empty() || data.size() > kExpeditedBytes;
  return t;
}

Frame ClientTransfer::first_request() const noexcept {
  SdoFrame r;
  r.node = node_;
  r.index = index_;
  r.sub = sub_;
  if (upload_) {
    r.command = Command::initiate_upload;
  } else {
    r.command = Command::initiate_download;
    r.expedited = !segmented_;
    r.size_indicated = true;
    r.size = static_cast<std::uint32_t>(out_.size());
    if (r.expedited) {
      r.length = static_cast<std::uint8_t>(out_.size());
      std::memcpy(r.data.data(), out_.data(), out_.size());
    }
  }
  Frame f;
  if (encode_request(r, f) != Status::ok) {
    f = Frame{};  // only for a node id outside 1..127: nothing answers it
  }
  return f;
}

ClientTransfer::Progress ClientTransfer::client_abort(SdoAbort code, Frame& next) noexcept {
  phase_ = Phase::finished;
  client_abort_ = true;
  abort_code_ = static_cast<std::uint32_t>(code);
  next = abort_frame(node_, index_, sub_, abort_code_, true);
  return Progress::aborted;
}

ClientTransfer::Progress ClientTransfer::next_download_segment(Frame& next) noexcept {
  SdoFrame s;
  s.command = Command::download_segment;
  s.node = node_;
  s.toggle = toggle_;
  pending_ = std::min(kSegmentBytes, out_.size() - offset_);
  s.length = static_cast<std::uint8_t>(pending_);
  s.last = offset_ + pending_ == out_.size();
  std::memcpy(s.data.data(), out_.data() + offset_, pending_);
  if (encode_request(s, next) != Status::ok) {
    return client_abort(SdoAbort::general, next);
  }
  return Progress::send;
}

ClientTransfer::Progress ClientTransfer::on_upload(const SdoFrame& r, Frame& next) noexcept {
  if (phase_ == Phase::initiate) {
    if (r.command != Command::initiate_upload_response || r.index != index_ || r.sub != sub_) {
      return Progress::ignored;
    }
    if (r.expedited) {
      if (r.length > in_.size()) {
        return client_abort(SdoAbort::out_of_memory, next);
      }
      std::memcpy(in_.data(), r.data.data(), r.length);
      offset_ = r.length;
      announced_ = r.length;
      phase_ = Phase::finished;
      return Progress::done;
    }
    segmented_ = true;
    announced_ = r.size_indicated ? r.size : 0;
    if (r.size_indicated && r.size > in_.size()) {
      return client_abort(SdoAbort::out_of_memory, next);
    }
    phase_ = Phase::segments;
    toggle_ = false;
  } else {
    if (r.command != Command::upload_segment) {
      return Progress::ignored;  // e.g. a late duplicate of the initiate response
    }
    if (r.toggle != toggle_) {
      return client_abort(SdoAbort::toggle_bit, next);
    }
    if (offset_ + r.length > in_.size()) {
      return client_abort(SdoAbort::out_of_memory, next);
    }
    std::memcpy(in_.data() + offset_, r.data.data(), r.length);
    offset_ += r.length;
    if (r.last) {
      if (announced_ != 0 && offset_ != announced_) {
        return client_abort(SdoAbort::length_mismatch, next);
      }
      phase_ = Phase::finished;
      return Progress::done;
    }
    toggle_ = !toggle_;
  }
  SdoFrame req;
  req.command = Command::upload_segment_request;
  req.node = node_;
  req.toggle = toggle_;
  if (encode_request(req, next) != Status::ok) {
    return client_abort(SdoAbort::general, next);
  }
  return Progress::send;
}

ClientTransfer::Progress ClientTransfer::on_download(const SdoFrame& r, Frame& next) noexcept {
  if (phase_ == Phase::initiate) {
    if (r.command != Command::initiate_download_response || r.index != index_ || r.sub != sub_) {
      return Progress::ignored;
    }
    if (!segmented_) {
      offset_ = out_.size();
      phase_ = Phase::finished;
      return Progress::done;
    }
    phase_ = Phase::segments;
    toggle_ = false;
    return next_download_segment(next);
  }
  if (r.command != Command::download_segment_response) {
    return Progress::ignored;
  }
  if (r.toggle != toggle_) {
    return client_abort(SdoAbort::toggle_bit, next);
  }
  offset_ += pending_;
  pending_ = 0;
  if (offset_ >= out_.size()) {
    phase_ = Phase::finished;
    return Progress::done;
  }
  toggle_ = !toggle_;
  return next_download_segment(next);
}

ClientTransfer::Progress ClientTransfer::on_response(const Frame& in, Frame& next) noexcept {
  if (phase_ == Phase::finished) {
    return Progress::ignored;
  }
  SdoFrame r;
  if (decode_response(in, r) != Status::ok) {
    if (is_valid(in) && in.id == canopen::cob_sdo_tx(node_) &&
        decode_response(in, r) == Status::unsupported) {
      return client_abort(SdoAbort::bad_command, next);  // block transfer: not ours
    }
    return Progress::ignored;
  }
  if (r.node != node_) {
    return Progress::ignored;
  }
  if (r.command == Command::abort) {
    // An abort names the object (CiA 301); one for another object is a late answer.
    if (r.index != index_ || r.sub != sub_) {
      return Progress::ignored;
    }
    phase_ = Phase::finished;
    abort_code_ = r.abort_code;
    return Progress::aborted;
  }
  return upload_ ? on_upload(r, next) : on_download(r, next);
}

}  // namespace kr210::can_backend::sdo
