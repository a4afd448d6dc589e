// libFuzzer target: every CANopen / CiA 402 decoder on arbitrary frames.
//
// Input layout: [id lo, id hi, len, flags, mapping seed lo, mapping seed hi, data...]. Bytes past
// `len` are filled with a poison pattern so that a decoder reading past len would change its result
// (checked for the SDO and PDO decoders by decoding a second copy with a different poison). Decoded
// messages that encode again must encode to the same frame.
#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/cia402.hpp"
#include "kr210/can_backend/sdo.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace co = kr210::can_backend::canopen;
namespace cia = kr210::can_backend::cia402;
using kr210::can_backend::Frame;

namespace {

void check(bool ok) {
  if (!ok) {
    __builtin_trap();
  }
}

bool same_payload(const Frame& a, const Frame& b) {
  return a.id == b.id && a.len == b.len && std::memcmp(a.data.data(), b.data.data(), a.len) == 0;
}

void fuzz_frame(const Frame& f, const Frame& g, std::uint16_t map_seed) {
  co::NmtMessage nmt;
  if (co::decode_nmt(f, nmt) == co::Status::ok) {
    Frame again;
    check(co::encode_nmt(nmt.command, nmt.node, again) == co::Status::ok);
    check(same_payload(again, f));
  }
  std::uint8_t counter = 0;
  if (co::decode_sync(f, counter) == co::Status::ok) {
    Frame again;
    check(co::encode_sync(counter, again) == co::Status::ok);
    check(same_payload(again, f));
  }
  co::Heartbeat hb;
  if (co::decode_heartbeat(f, hb) == co::Status::ok) {
    Frame again;
    check(co::encode_heartbeat(hb.node, hb.state, again) == co::Status::ok);
    check(same_payload(again, f));
  }
  co::Emcy emcy;
  if (co::decode_emcy(f, emcy) == co::Status::ok) {
    Frame again;
    check(co::encode_emcy(emcy, again) == co::Status::ok);
    check(same_payload(again, f));
  }
  co::SdoMessage s1;
  co::SdoMessage s2;
  const co::Status rq = co::decode_sdo_request(f, s1);
  check(rq == co::decode_sdo_request(g, s2));
  if (rq == co::Status::ok) {
    check(s1.value == s2.value && s1.size == s2.size && s1.index == s2.index);
    Frame again;
    check(co::encode_sdo_request(s1, again) == co::Status::ok);
    check(again.id == f.id && again.len == 8);
  }
  const co::Status rs = co::decode_sdo_response(f, s1);
  check(rs == co::decode_sdo_response(g, s2));
  if (rs == co::Status::ok) {
    check(s1.value == s2.value);
    Frame again;
    check(co::encode_sdo_response(s1, again) == co::Status::ok);
    check(again.id == f.id);
  }
  // Segmented SDO: what decodes re-encodes to a frame that decodes the same, both ways; a client
  // transfer fed the frame never writes past its buffer.
  namespace sdo = kr210::can_backend::sdo;
  for (const bool request : {true, false}) {
    sdo::SdoFrame a;
    if ((request ? sdo::decode_request(f, a) : sdo::decode_response(f, a)) != co::Status::ok) {
      continue;
    }
    check(a.length <= sdo::kSegmentBytes);
    Frame again;
    check((request ? sdo::encode_request(a, again) : sdo::encode_response(a, again)) ==
          co::Status::ok);
    sdo::SdoFrame b;
    check((request ? sdo::decode_request(again, b) : sdo::decode_response(again, b)) ==
          co::Status::ok);
    check(b.command == a.command && b.toggle == a.toggle && b.length == a.length &&
          std::memcmp(a.data.data(), b.data.data(), a.length) == 0);
  }
  {
    std::array<std::uint8_t, 16> buffer{};
    const auto node = static_cast<co::NodeId>(f.id >= 0x581 && f.id <= 0x5FF ? f.id - 0x580 : 1);
    auto up = sdo::ClientTransfer::upload(node, 0x1008, 0, buffer);
    Frame next;
    for (int i = 0; i < 3; ++i) {
      (void)up.on_response(i == 1 ? g : f, next);
      check(up.transferred() <= buffer.size());
    }
    auto down = sdo::ClientTransfer::download(node, 0x1008, 0, buffer);
    (void)down.on_response(f, next);
    check(down.transferred() <= buffer.size());
  }
  // PDO decoding with a mapping derived from the frame itself (odd bit widths included).
  co::PdoMapping map;
  std::uint32_t x = map_seed | 0x10000u;  // xorshift: entry count and widths from the seed
  const std::size_t entries = map_seed % 10;
  for (std::size_t i = 0; i < entries; ++i) {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    (void)map.add(0x6000, static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(x % 70));
  }
  co::PdoValues v1{};
  co::PdoValues v2{};
  const co::Status ps = co::decode_pdo(f, f.id, map, v1);
  check(ps == co::decode_pdo(g, g.id, map, v2));
  if (ps == co::Status::ok) {
    check(v1 == v2);
    Frame again;
    if (co::encode_pdo(f.id, map, v1, kr210::can_backend::is_fd(f), again) == co::Status::ok) {
      // Every mapped bit round-trips.
      co::PdoValues v3{};
      check(co::decode_pdo(again, again.id, map, v3) == co::Status::ok);
      check(v3 == v1);
    }
  }
  (void)co::classify(f.id);
  // CiA 402 tables on the payload.
  const auto sw = kr210::can_backend::load_le<std::uint16_t>(f.data.data());
  const cia::State st = cia::decode_statusword(sw);
  check(cia::decode_statusword(cia::encode_state(st)) == st);
  const auto cw = kr210::can_backend::load_le<std::uint16_t>(f.data.data() + 2);
  (void)cia::drive_transition(st, cw, static_cast<std::uint16_t>(~cw));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kHeader = 6;
  if (size < kHeader) {
    return 0;
  }
  Frame f;
  f.id = static_cast<std::uint32_t>(data[0] | (data[1] << 8)) & 0x1FFFFFFFu;
  f.len = data[2];
  f.flags = data[3];
  const auto map_seed = static_cast<std::uint16_t>(data[4] | (data[5] << 8));
  // Bytes inside len come from the input (zero when it is short); bytes past len are poison,
  // different in the two copies.
  f.data.fill(0xA5);
  Frame g = f;
  g.data.fill(0x5A);
  const std::size_t inside = std::min<std::size_t>(f.len, f.data.size());
  const std::size_t copy = std::min(inside, size - kHeader);
  for (std::size_t i = 0; i < inside; ++i) {
    f.data[i] = g.data[i] = i < copy ? data[kHeader + i] : 0;
  }
  fuzz_frame(f, g, map_seed);

  // A master-side state machine fed statuswords from the input.
  cia::DriveStateMachine sm(std::chrono::milliseconds(20));
  sm.request(static_cast<cia::Target>(data[3] % 4), std::chrono::nanoseconds(0));
  for (std::size_t i = kHeader; i + 1 < size && i < kHeader + 64; i += 2) {
    const auto step = sm.update(static_cast<std::uint16_t>(data[i] | (data[i + 1] << 8)),
                                std::chrono::milliseconds(static_cast<int>(i)));
    check(step.progress != cia::Progress::reached || step.state != cia::State::fault);
  }
  return 0;
}
