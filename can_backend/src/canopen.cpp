// CiA 301 codec: pure functions over Frame. No allocation, no exceptions, no clock.
#include "kr210/can_backend/canopen.hpp"

namespace kr210::can_backend::canopen {
namespace {

// A fresh classical frame: zeroed payload so unused bytes never leak old data.
void start_frame(Frame& out, std::uint32_t id, std::uint8_t len) noexcept {
  out.id = id;
  out.len = len;
  out.flags = 0;
  out.data.fill(0);
}

// The checks every decoder starts with: a valid, standard-id data frame.
[[nodiscard]] bool is_standard_data_frame(const Frame& in) noexcept {
  return is_valid(in) && !is_rtr(in) && !is_extended(in);
}

[[nodiscard]] bool valid_node(NodeId node) noexcept {
  return node >= 1 && node <= kMaxNodeId;
}

// SDO command specifier bits.
constexpr std::uint8_t kCsShift = 5;
constexpr std::uint8_t kCcsDownload = 1;
constexpr std::uint8_t kCcsUpload = 2;
constexpr std::uint8_t kScsUpload = 2;
constexpr std::uint8_t kScsDownload = 3;
constexpr std::uint8_t kCsAbort = 4;
constexpr std::uint8_t kCsBlockUpload = 5;
constexpr std::uint8_t kCsBlockDownload = 6;
constexpr std::uint8_t kBitExpedited = 0x02;
constexpr std::uint8_t kBitSizeIndicated = 0x01;
constexpr std::uint8_t kSdoLen = 8;

void put_multiplexer(Frame& out, std::uint16_t index, std::uint8_t sub) noexcept {
  store_le<std::uint16_t>(out.data.data() + 1, index);
  out.data[3] = sub;
}

[[nodiscard]] Status encode_expedited(std::uint8_t cs, const SdoMessage& msg, Frame& out,
                                      std::uint32_t cob) noexcept {
  if (msg.size < 1 || msg.size > 4) {
    return Status::wrong_length;
  }
  start_frame(out, cob, kSdoLen);
  const auto unused = static_cast<std::uint8_t>(4 - msg.size);
  out.data[0] = static_cast<std::uint8_t>((cs << kCsShift) | (unused << 2) | kBitExpedited |
                                          kBitSizeIndicated);
  put_multiplexer(out, msg.index, msg.sub);
  for (std::uint8_t i = 0; i < msg.size; ++i) {
    out.data[4 + i] = static_cast<std::uint8_t>(msg.value >> (8 * i));
  }
  return Status::ok;
}

void encode_no_data(std::uint8_t cs, const SdoMessage& msg, Frame& out,
                    std::uint32_t cob) noexcept {
  start_frame(out, cob, kSdoLen);
  out.data[0] = static_cast<std::uint8_t>(cs << kCsShift);
  put_multiplexer(out, msg.index, msg.sub);
  if (msg.kind == SdoKind::abort) {
    store_le<std::uint32_t>(out.data.data() + 4, msg.value);
  }
}

// Common part of both SDO decoders: class and length checks, multiplexer and node.
[[nodiscard]] Status decode_sdo_common(const Frame& in, std::uint32_t base,
                                       SdoMessage& out) noexcept {
  if (!is_standard_data_frame(in)) {
    return Status::not_data_frame;
  }
  if (in.id <= base || in.id > base + kMaxNodeId) {
    return Status::wrong_cob_id;
  }
  if (is_fd(in) || in.len != kSdoLen) {
    return Status::wrong_length;
  }
  out = SdoMessage{};
  out.node = static_cast<NodeId>(in.id - base);
  out.index = load_le<std::uint16_t>(in.data.data() + 1);
  out.sub = in.data[3];
  return Status::ok;
}

// Expedited data of an initiate frame. Without the size bit, all 4 bytes count.
[[nodiscard]] Status decode_expedited_data(const Frame& in, SdoMessage& out) noexcept {
  const std::uint8_t cmd = in.data[0];
  if ((cmd & kBitExpedited) == 0) {
    return Status::unsupported;  // segmented transfer
  }
  const std::uint8_t unused = (cmd & kBitSizeIndicated) != 0 ? ((cmd >> 2) & 0x03) : 0;
  out.size = static_cast<std::uint8_t>(4 - unused);
  out.value = 0;
  for (std::uint8_t i = 0; i < out.size; ++i) {
    out.value |= static_cast<std::uint32_t>(in.data[4 + i]) << (8 * i);
  }
  return Status::ok;
}

// Bit-level little-endian field access for PDO packing (LSB first, as CiA 301 maps objects).
void put_bits(std::uint8_t* buf, std::size_t bit_offset, unsigned bits,
              std::uint64_t value) noexcept {
  for (unsigned i = 0; i < bits; ++i) {
    const std::size_t pos = bit_offset + i;
    const auto mask = static_cast<std::uint8_t>(1u << (pos % 8));
    if (((value >> i) & 1u) != 0) {
      buf[pos / 8] = static_cast<std::uint8_t>(buf[pos / 8] | mask);
    } else {
      buf[pos / 8] = static_cast<std::uint8_t>(buf[pos / 8] & ~mask);
    }
  }
}

[[nodiscard]] std::uint64_t get_bits(const std::uint8_t* buf, std::size_t bit_offset,
                                     unsigned bits) noexcept {
  // Whole-byte fast path: mappings are almost always byte aligned.
  if (bit_offset % 8 == 0 && bits % 8 == 0) {
    std::uint64_t v = 0;
    for (unsigned b = 0; b < bits / 8; ++b) {
      v |= static_cast<std::uint64_t>(buf[bit_offset / 8 + b]) << (8 * b);
    }
    return v;
  }
  std::uint64_t v = 0;
  for (unsigned i = 0; i < bits; ++i) {
    const std::size_t pos = bit_offset + i;
    if (((buf[pos / 8] >> (pos % 8)) & 1u) != 0) {
      v |= std::uint64_t{1} << i;
    }
  }
  return v;
}

}  // namespace

const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::ok:
      return "ok";
    case Status::wrong_length:
      return "wrong_length";
    case Status::wrong_cob_id:
      return "wrong_cob_id";
    case Status::bad_command:
      return "bad_command";
    case Status::bad_node:
      return "bad_node";
    case Status::not_data_frame:
      return "not_data_frame";
    case Status::bad_mapping:
      return "bad_mapping";
    case Status::unsupported:
      return "unsupported";
  }
  return "?";
}

CobInfo classify(std::uint32_t cob_id) noexcept {
  CobInfo info;
  if (cob_id > kStdIdMask) {
    return info;
  }
  const std::uint32_t function = cob_id & 0x780u;
  const auto node = static_cast<NodeId>(cob_id & 0x7Fu);
  if (cob_id == kCobNmt) {
    info.cls = CobClass::nmt;
    return info;
  }
  if (cob_id == kCobSync) {
    info.cls = CobClass::sync;
    return info;
  }
  if (cob_id == kCobTime) {
    info.cls = CobClass::time;
    return info;
  }
  if (node == 0) {
    return info;
  }
  info.node = node;
  switch (function) {
    case 0x080:
      info.cls = CobClass::emcy;
      break;
    case 0x180:
    case 0x280:
    case 0x380:
    case 0x480:
      info.cls = CobClass::tpdo;
      info.pdo = static_cast<std::uint8_t>((function - 0x080) / 0x100);
      break;
    case 0x200:
    case 0x300:
    case 0x400:
    case 0x500:
      info.cls = CobClass::rpdo;
      info.pdo = static_cast<std::uint8_t>((function - 0x100) / 0x100);
      break;
    case 0x580:
      info.cls = CobClass::sdo_tx;
      break;
    case 0x600:
      info.cls = CobClass::sdo_rx;
      break;
    case 0x700:
      info.cls = CobClass::heartbeat;
      break;
    default:
      info.node = 0;
      break;
  }
  return info;
}

// ---- NMT ---------------------------------------------------------------------------------------

namespace {
[[nodiscard]] bool valid_nmt_command(std::uint8_t c) noexcept {
  return c == 0x01 || c == 0x02 || c == 0x80 || c == 0x81 || c == 0x82;
}
[[nodiscard]] bool valid_nmt_state(std::uint8_t s) noexcept {
  return s == 0x00 || s == 0x04 || s == 0x05 || s == 0x7F;
}
}  // namespace

Status encode_nmt(NmtCommand command, NodeId node, Frame& out) noexcept {
  if (node > kMaxNodeId) {
    return Status::bad_node;
  }
  if (!valid_nmt_command(static_cast<std::uint8_t>(command))) {
    return Status::bad_command;
  }
  start_frame(out, kCobNmt, 2);
  out.data[0] = static_cast<std::uint8_t>(command);
  out.data[1] = node;
  return Status::ok;
}

Status decode_nmt(const Frame& in, NmtMessage& out) noexcept {
  if (!is_standard_data_frame(in)) {
    return Status::not_data_frame;
  }
  if (in.id != kCobNmt) {
    return Status::wrong_cob_id;
  }
  if (is_fd(in) || in.len != 2) {
    return Status::wrong_length;
  }
  if (!valid_nmt_command(in.data[0])) {
    return Status::bad_command;
  }
  if (in.data[1] > kMaxNodeId) {
    return Status::bad_node;
  }
  out.command = static_cast<NmtCommand>(in.data[0]);
  out.node = in.data[1];
  return Status::ok;
}

// ---- SYNC --------------------------------------------------------------------------------------

Status encode_sync(std::uint8_t counter, Frame& out) noexcept {
  if (counter > 240) {
    return Status::bad_command;
  }
  start_frame(out, kCobSync, counter == 0 ? 0 : 1);
  out.data[0] = counter;
  return Status::ok;
}

Status decode_sync(const Frame& in, std::uint8_t& counter) noexcept {
  if (!is_standard_data_frame(in)) {
    return Status::not_data_frame;
  }
  if (in.id != kCobSync) {
    return Status::wrong_cob_id;
  }
  if (is_fd(in) || in.len > 1) {
    return Status::wrong_length;
  }
  if (in.len == 1 && (in.data[0] == 0 || in.data[0] > 240)) {
    return Status::bad_command;
  }
  counter = in.len == 1 ? in.data[0] : 0;
  return Status::ok;
}

// ---- Heartbeat ---------------------------------------------------------------------------------

Status encode_heartbeat(NodeId node, NmtState state, Frame& out) noexcept {
  if (!valid_node(node)) {
    return Status::bad_node;
  }
  if (!valid_nmt_state(static_cast<std::uint8_t>(state))) {
    return Status::bad_command;
  }
  start_frame(out, cob_heartbeat(node), 1);
  out.data[0] = static_cast<std::uint8_t>(state);
  return Status::ok;
}

Status decode_heartbeat(const Frame& in, Heartbeat& out) noexcept {
  if (!is_standard_data_frame(in)) {
    return Status::not_data_frame;
  }
  if (in.id <= kCobHeartbeatBase || in.id > kCobHeartbeatBase + kMaxNodeId) {
    return Status::wrong_cob_id;
  }
  if (is_fd(in) || in.len != 1) {
    return Status::wrong_length;
  }
  if (!valid_nmt_state(in.data[0])) {
    return Status::bad_command;
  }
  out.node = static_cast<NodeId>(in.id - kCobHeartbeatBase);
  out.state = static_cast<NmtState>(in.data[0]);
  return Status::ok;
}

// ---- EMCY --------------------------------------------------------------------------------------

Status encode_emcy(const Emcy& emcy, Frame& out) noexcept {
  if (!valid_node(emcy.node)) {
    return Status::bad_node;
  }
  start_frame(out, cob_emcy(emcy.node), 8);
  store_le<std::uint16_t>(out.data.data(), emcy.error_code);
  out.data[2] = emcy.error_register;
  for (std::size_t i = 0; i < emcy.vendor.size(); ++i) {
    out.data[3 + i] = emcy.vendor[i];
  }
  return Status::ok;
}

Status decode_emcy(const Frame& in, Emcy& out) noexcept {
  if (!is_standard_data_frame(in)) {
    return Status::not_data_frame;
  }
  if (in.id <= kCobEmcyBase || in.id > kCobEmcyBase + kMaxNodeId) {
    return Status::wrong_cob_id;
  }
  if (is_fd(in) || in.len != 8) {
    return Status::wrong_length;
  }
  out.node = static_cast<NodeId>(in.id - kCobEmcyBase);
  out.error_code = load_le<std::uint16_t>(in.data.data());
  out.error_register = in.data[2];
  for (std::size_t i = 0; i < out.vendor.size(); ++i) {
    out.vendor[i] = in.data[3 + i];
  }
  return Status::ok;
}

// ---- SDO ---------------------------------------------------------------------------------------

Status encode_sdo_request(const SdoMessage& msg, Frame& out) noexcept {
  if (!valid_node(msg.node)) {
    return Status::bad_node;
  }
  const std::uint32_t cob = cob_sdo_rx(msg.node);
  switch (msg.kind) {
    case SdoKind::upload_request:
      encode_no_data(kCcsUpload, msg, out, cob);
      return Status::ok;
    case SdoKind::download_request:
      return encode_expedited(kCcsDownload, msg, out, cob);
    case SdoKind::abort:
      encode_no_data(kCsAbort, msg, out, cob);
      return Status::ok;
    case SdoKind::upload_response:
    case SdoKind::download_response:
      break;
  }
  return Status::bad_command;
}

Status encode_sdo_response(const SdoMessage& msg, Frame& out) noexcept {
  if (!valid_node(msg.node)) {
    return Status::bad_node;
  }
  const std::uint32_t cob = cob_sdo_tx(msg.node);
  switch (msg.kind) {
    case SdoKind::upload_response:
      return encode_expedited(kScsUpload, msg, out, cob);
    case SdoKind::download_response:
      encode_no_data(kScsDownload, msg, out, cob);
      return Status::ok;
    case SdoKind::abort:
      encode_no_data(kCsAbort, msg, out, cob);
      return Status::ok;
    case SdoKind::upload_request:
    case SdoKind::download_request:
      break;
  }
  return Status::bad_command;
}

Status decode_sdo_request(const Frame& in, SdoMessage& out) noexcept {
  SdoMessage msg;
  const Status st = decode_sdo_common(in, kCobSdoRxBase, msg);
  if (st != Status::ok) {
    return st;
  }
  const std::uint8_t cs = static_cast<std::uint8_t>(in.data[0] >> kCsShift);
  switch (cs) {
    case kCcsUpload:
      if ((in.data[0] & 0x1F) != 0) {
        return Status::bad_command;  // reserved bits must be 0
      }
      msg.kind = SdoKind::upload_request;
      break;
    case kCcsDownload: {
      msg.kind = SdoKind::download_request;
      const Status data = decode_expedited_data(in, msg);
      if (data != Status::ok) {
        return data;
      }
      break;
    }
    case kCsAbort:
      msg.kind = SdoKind::abort;
      msg.value = load_le<std::uint32_t>(in.data.data() + 4);
      break;
    case 0:  // download segment
    case 3:  // upload segment
    case kCsBlockUpload:
    case kCsBlockDownload:
      return Status::unsupported;
    default:
      return Status::bad_command;
  }
  out = msg;
  return Status::ok;
}

Status decode_sdo_response(const Frame& in, SdoMessage& out) noexcept {
  SdoMessage msg;
  const Status st = decode_sdo_common(in, kCobSdoTxBase, msg);
  if (st != Status::ok) {
    return st;
  }
  const std::uint8_t cs = static_cast<std::uint8_t>(in.data[0] >> kCsShift);
  switch (cs) {
    case kScsUpload: {
      msg.kind = SdoKind::upload_response;
      const Status data = decode_expedited_data(in, msg);
      if (data != Status::ok) {
        return data;
      }
      break;
    }
    case kScsDownload:
      if ((in.data[0] & 0x1F) != 0) {
        return Status::bad_command;
      }
      msg.kind = SdoKind::download_response;
      break;
    case kCsAbort:
      msg.kind = SdoKind::abort;
      msg.value = load_le<std::uint32_t>(in.data.data() + 4);
      break;
    case 0:  // upload segment response
    case 1:  // download segment response
    case kCsBlockUpload:
    case kCsBlockDownload:
      return Status::unsupported;
    default:
      return Status::bad_command;
  }
  out = msg;
  return Status::ok;
}

// ---- PDO ---------------------------------------------------------------------------------------

std::size_t PdoMapping::total_bits() const noexcept {
  std::size_t bits = 0;
  for (std::uint8_t i = 0; i < count && i < kMaxPdoEntries; ++i) {
    bits += entries[i].bits;
  }
  return bits;
}

bool PdoMapping::add(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) noexcept {
  if (count >= kMaxPdoEntries) {
    return false;
  }
  entries[count++] = PdoEntry{index, sub, bits};
  return true;
}

Status validate(const PdoMapping& mapping, bool fd) noexcept {
  if (mapping.count > kMaxPdoEntries) {
    return Status::bad_mapping;
  }
  for (const PdoEntry& e : mapping.view()) {
    if (e.bits == 0 || e.bits > 64) {
      return Status::bad_mapping;
    }
  }
  const std::size_t limit_bits = 8 * (fd ? kFdMaxLen : kClassicMaxLen);
  return mapping.total_bits() <= limit_bits ? Status::ok : Status::bad_mapping;
}

Status encode_pdo(std::uint32_t cob_id, const PdoMapping& mapping, const PdoValues& values, bool fd,
                  Frame& out) noexcept {
  if (cob_id > kStdIdMask) {
    return Status::wrong_cob_id;
  }
  const Status st = validate(mapping, fd);
  if (st != Status::ok) {
    return st;
  }
  const std::size_t bytes = mapping.byte_length();
  start_frame(out, cob_id, static_cast<std::uint8_t>(fd ? fd_padded_len(bytes) : bytes));
  if (fd) {
    out.flags = kFlagFd | kFlagBrs;
  }
  std::size_t offset = 0;
  for (std::uint8_t i = 0; i < mapping.count; ++i) {
    const unsigned bits = mapping.entries[i].bits;
    if (offset % 8 == 0 && bits % 8 == 0) {
      for (unsigned b = 0; b < bits / 8; ++b) {
        out.data[offset / 8 + b] = static_cast<std::uint8_t>(values[i] >> (8 * b));
      }
    } else {
      put_bits(out.data.data(), offset, bits, values[i]);
    }
    offset += bits;
  }
  return Status::ok;
}

Status decode_pdo(const Frame& in, std::uint32_t cob_id, const PdoMapping& mapping,
                  PdoValues& values) noexcept {
  if (!is_standard_data_frame(in)) {
    return Status::not_data_frame;
  }
  if (in.id != cob_id) {
    return Status::wrong_cob_id;
  }
  if (mapping.count > kMaxPdoEntries) {
    return Status::bad_mapping;
  }
  for (const PdoEntry& e : mapping.view()) {
    if (e.bits == 0 || e.bits > 64) {
      return Status::bad_mapping;
    }
  }
  const std::size_t bytes = mapping.byte_length();
  const std::size_t expected = is_fd(in) ? fd_padded_len(bytes) : bytes;
  if (bytes > kFdMaxLen || in.len != expected) {
    return Status::wrong_length;
  }
  std::size_t offset = 0;
  for (std::uint8_t i = 0; i < mapping.count; ++i) {
    const unsigned bits = mapping.entries[i].bits;
    values[i] = get_bits(in.data.data(), offset, bits);
    offset += bits;
  }
  return Status::ok;
}

}  // namespace kr210::can_backend::canopen
