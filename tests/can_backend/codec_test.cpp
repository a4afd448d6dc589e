// CiA 301 codec: round trips, the reference candump frames, malformed frames, no allocation.
#include "kr210/can_backend/canopen.hpp"

#include <gtest/gtest.h>

#include <random>

#include "alloc_guard.hpp"

namespace co = kr210::can_backend::canopen;
using kr210::can_backend::Frame;

namespace {

Frame make(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (std::uint8_t b : bytes) {
    f.data[i++] = b;
  }
  return f;
}

}  // namespace

TEST(CanFrame, DlcTableAndValidity) {
  using namespace kr210::can_backend;
  EXPECT_EQ(dlc_to_len(9), 12);
  EXPECT_EQ(dlc_to_len(15), 64);
  EXPECT_EQ(len_to_dlc(13), 10);
  EXPECT_EQ(fd_padded_len(9), 12);
  EXPECT_EQ(fd_padded_len(49), 64);
  EXPECT_TRUE(is_valid_fd_len(48));
  EXPECT_FALSE(is_valid_fd_len(47));
  Frame f;
  f.len = 9;
  EXPECT_FALSE(is_valid(f));  // classical > 8
  f.flags = kFlagFd;
  EXPECT_FALSE(is_valid(f));  // 9 is no FD length
  f.len = 12;
  EXPECT_TRUE(is_valid(f));
  f.flags = kFlagFd | kFlagRtr;
  EXPECT_FALSE(is_valid(f));
  f = Frame{};
  f.id = 0x800;
  EXPECT_FALSE(is_valid(f));
  f.flags = kFlagExt;
  EXPECT_TRUE(is_valid(f));
}

TEST(CanFrame, LittleEndianHelpersStayInsideLen) {
  using namespace kr210::can_backend;
  Frame f;
  f.len = 6;
  ASSERT_TRUE(put_le<std::int32_t>(f, 2, -2));
  std::int32_t v = 0;
  ASSERT_TRUE(get_le(f, 2, v));
  EXPECT_EQ(v, -2);
  EXPECT_EQ(f.data[2], 0xFE);
  EXPECT_EQ(f.data[5], 0xFF);
  EXPECT_FALSE(get_le(f, 3, v));  // would read byte 6
  EXPECT_FALSE(put_le<std::uint32_t>(f, 61, 1));
}

TEST(CanopenCodec, ClassifiesPredefinedConnectionSet) {
  EXPECT_EQ(co::classify(0x000).cls, co::CobClass::nmt);
  EXPECT_EQ(co::classify(0x080).cls, co::CobClass::sync);
  EXPECT_EQ(co::classify(0x083).cls, co::CobClass::emcy);
  const co::CobInfo t1 = co::classify(0x183);
  EXPECT_EQ(t1.cls, co::CobClass::tpdo);
  EXPECT_EQ(t1.pdo, 1);
  EXPECT_EQ(t1.node, 3);
  const co::CobInfo r2 = co::classify(0x303);
  EXPECT_EQ(r2.cls, co::CobClass::rpdo);
  EXPECT_EQ(r2.pdo, 2);
  EXPECT_EQ(co::classify(0x283).pdo, 2);
  EXPECT_EQ(co::classify(0x583).cls, co::CobClass::sdo_tx);
  EXPECT_EQ(co::classify(0x603).cls, co::CobClass::sdo_rx);
  EXPECT_EQ(co::classify(0x703).cls, co::CobClass::heartbeat);
  EXPECT_EQ(co::classify(0x700).cls, co::CobClass::unknown);
  EXPECT_EQ(co::cob_tpdo(4, 6), 0x486u);
  EXPECT_EQ(co::cob_rpdo(1, 6), 0x206u);
}

TEST(CanopenCodec, NmtRoundTripForEveryCommand) {
  for (co::NmtCommand c :
       {co::NmtCommand::start, co::NmtCommand::stop, co::NmtCommand::enter_pre_operational,
        co::NmtCommand::reset_node, co::NmtCommand::reset_communication}) {
    Frame f;
    ASSERT_EQ(co::encode_nmt(c, 5, f), co::Status::ok);
    EXPECT_EQ(f.id, 0x000u);
    EXPECT_EQ(f.len, 2);
    EXPECT_EQ(f.data[0], static_cast<std::uint8_t>(c));
    co::NmtMessage m;
    ASSERT_EQ(co::decode_nmt(f, m), co::Status::ok);
    EXPECT_EQ(m.command, c);
    EXPECT_EQ(m.node, 5);
  }
  Frame f;
  EXPECT_EQ(co::encode_nmt(co::NmtCommand::start, 128, f), co::Status::bad_node);
  co::NmtMessage m;
  EXPECT_EQ(co::decode_nmt(make(0x000, {0x03, 0x01}), m), co::Status::bad_command);
  EXPECT_EQ(co::decode_nmt(make(0x000, {0x01}), m), co::Status::wrong_length);
  EXPECT_EQ(co::decode_nmt(make(0x001, {0x01, 0x01}), m), co::Status::wrong_cob_id);
  EXPECT_EQ(co::decode_nmt(make(0x000, {0x01, 0x80}), m), co::Status::bad_node);
}

TEST(CanopenCodec, ReferenceCandumpSync) {
  // candump: "can0  080   [0]"
  std::uint8_t counter = 99;
  ASSERT_EQ(co::decode_sync(make(0x080, {}), counter), co::Status::ok);
  EXPECT_EQ(counter, 0);
  Frame f;
  ASSERT_EQ(co::encode_sync(0, f), co::Status::ok);
  EXPECT_EQ(f.id, 0x080u);
  EXPECT_EQ(f.len, 0);
  ASSERT_EQ(co::encode_sync(7, f), co::Status::ok);
  ASSERT_EQ(co::decode_sync(f, counter), co::Status::ok);
  EXPECT_EQ(counter, 7);
  EXPECT_EQ(co::decode_sync(make(0x080, {0, 0}), counter), co::Status::wrong_length);
  EXPECT_EQ(co::decode_sync(make(0x080, {241}), counter), co::Status::bad_command);
  EXPECT_EQ(co::encode_sync(241, f), co::Status::bad_command);
}

TEST(CanopenCodec, ReferenceCandumpHeartbeatOperational) {
  // candump: "can0  703   [1]  05"
  co::Heartbeat hb;
  ASSERT_EQ(co::decode_heartbeat(make(0x703, {0x05}), hb), co::Status::ok);
  EXPECT_EQ(hb.node, 3);
  EXPECT_EQ(hb.state, co::NmtState::operational);
  Frame f;
  ASSERT_EQ(co::encode_heartbeat(3, co::NmtState::boot_up, f), co::Status::ok);
  EXPECT_EQ(f, make(0x703, {0x00}));
  ASSERT_EQ(co::encode_heartbeat(1, co::NmtState::pre_operational, f), co::Status::ok);
  EXPECT_EQ(f, make(0x701, {0x7F}));
  EXPECT_EQ(co::decode_heartbeat(make(0x703, {0x06}), hb), co::Status::bad_command);
  EXPECT_EQ(co::decode_heartbeat(make(0x703, {0x05, 0}), hb), co::Status::wrong_length);
  EXPECT_EQ(co::decode_heartbeat(make(0x683, {0x05}), hb), co::Status::wrong_cob_id);
  EXPECT_EQ(co::decode_heartbeat(make(0x700, {0x05}), hb), co::Status::wrong_cob_id);
}

TEST(CanopenCodec, ReferenceCandumpTpdo1StatuswordPosition) {
  // candump: "can0  183   [6]  37 02 10 27 00 00": statusword 0x0237, position 10000.
  co::PdoMapping map;
  ASSERT_TRUE(map.add(0x6041, 0, 16));
  ASSERT_TRUE(map.add(0x6064, 0, 32));
  co::PdoValues v{};
  ASSERT_EQ(co::decode_pdo(make(0x183, {0x37, 0x02, 0x10, 0x27, 0x00, 0x00}), 0x183, map, v),
            co::Status::ok);
  EXPECT_EQ(v[0], 0x0237u);
  EXPECT_EQ(co::sign_extend(v[1], 32), 10000);
  EXPECT_EQ(co::decode_pdo(make(0x183, {0x37, 0x02, 0x10, 0x27, 0x00}), 0x183, map, v),
            co::Status::wrong_length);
  EXPECT_EQ(co::decode_pdo(make(0x283, {0x37, 0x02, 0x10, 0x27, 0x00, 0x00}), 0x183, map, v),
            co::Status::wrong_cob_id);
}

TEST(CanopenCodec, PdoRoundTripWithNegativeAndOddBitFields) {
  co::PdoMapping map;
  ASSERT_TRUE(map.add(0x6040, 0, 16));
  ASSERT_TRUE(map.add(0x607A, 0, 32));
  ASSERT_TRUE(map.add(0x2000, 1, 3));
  ASSERT_TRUE(map.add(0x2000, 2, 5));
  EXPECT_EQ(map.total_bits(), 56u);
  co::PdoValues in{};
  in[0] = 0x000F;
  in[1] = static_cast<std::uint32_t>(-123456);
  in[2] = 0x5;
  in[3] = 0x1B;
  Frame f;
  ASSERT_EQ(co::encode_pdo(0x201, map, in, false, f), co::Status::ok);
  EXPECT_EQ(f.len, 7);
  EXPECT_EQ(f.data[0], 0x0F);
  EXPECT_EQ(f.data[6], static_cast<std::uint8_t>(0x5 | (0x1B << 3)));
  co::PdoValues out{};
  ASSERT_EQ(co::decode_pdo(f, 0x201, map, out), co::Status::ok);
  EXPECT_EQ(out[0], in[0]);
  EXPECT_EQ(co::sign_extend(out[1], 32), -123456);
  EXPECT_EQ(out[2], in[2]);
  EXPECT_EQ(out[3], in[3]);
}

TEST(CanopenCodec, PdoFdPaddingAndMappingLimits) {
  co::PdoMapping map;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(map.add(0x607A, 0, 32));
  }
  co::PdoValues in{};
  in[0] = 1;
  in[1] = 2;
  in[2] = 3;
  Frame f;
  // 12 bytes: too long for classical, one FD length for FD.
  EXPECT_EQ(co::encode_pdo(0x181, map, in, false, f), co::Status::bad_mapping);
  ASSERT_EQ(co::encode_pdo(0x181, map, in, true, f), co::Status::ok);
  EXPECT_EQ(f.len, 12);
  EXPECT_TRUE(kr210::can_backend::is_fd(f));
  co::PdoValues out{};
  ASSERT_EQ(co::decode_pdo(f, 0x181, map, out), co::Status::ok);
  EXPECT_EQ(out[2], 3u);
  ASSERT_TRUE(map.add(0x6041, 0, 8));  // 13 bytes, padded to 16
  ASSERT_EQ(co::encode_pdo(0x181, map, in, true, f), co::Status::ok);
  EXPECT_EQ(f.len, 16);
  co::PdoMapping bad;
  ASSERT_TRUE(bad.add(0x6040, 0, 0));
  EXPECT_EQ(co::validate(bad, false), co::Status::bad_mapping);
}

TEST(CanopenCodec, EmcyRoundTrip) {
  co::Emcy e;
  e.node = 4;
  e.error_code = 0x2310;
  e.error_register = 0x03;
  e.vendor = {1, 2, 3, 4, 5};
  Frame f;
  ASSERT_EQ(co::encode_emcy(e, f), co::Status::ok);
  EXPECT_EQ(f, make(0x084, {0x10, 0x23, 0x03, 1, 2, 3, 4, 5}));
  co::Emcy d;
  ASSERT_EQ(co::decode_emcy(f, d), co::Status::ok);
  EXPECT_EQ(d.node, 4);
  EXPECT_EQ(d.error_code, 0x2310);
  EXPECT_EQ(d.error_register, 0x03);
  EXPECT_EQ(d.vendor, e.vendor);
  EXPECT_EQ(co::decode_emcy(make(0x084, {0x10, 0x23, 0x03}), d), co::Status::wrong_length);
  EXPECT_EQ(co::decode_emcy(make(0x080, {0, 0, 0, 0, 0, 0, 0, 0}), d), co::Status::wrong_cob_id);
}

TEST(CanopenCodec, SdoExpeditedUploadDownloadAndAbort) {
  Frame f;
  // Read 0x6041:00 from node 2: 40 41 60 00 00 00 00 00.
  ASSERT_EQ(co::encode_sdo_request(co::sdo_read(2, 0x6041, 0), f), co::Status::ok);
  EXPECT_EQ(f, make(0x602, {0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}));
  co::SdoMessage m;
  ASSERT_EQ(co::decode_sdo_request(f, m), co::Status::ok);
  EXPECT_EQ(m.kind, co::SdoKind::upload_request);
  EXPECT_EQ(m.index, 0x6041);
  EXPECT_EQ(m.node, 2);

  // Upload response, 2 bytes: 4B 41 60 00 37 02 00 00.
  co::SdoMessage r{co::SdoKind::upload_response, 2, 0x6041, 0, 2, 0x0237};
  ASSERT_EQ(co::encode_sdo_response(r, f), co::Status::ok);
  EXPECT_EQ(f, make(0x582, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0, 0}));
  ASSERT_EQ(co::decode_sdo_response(f, m), co::Status::ok);
  EXPECT_EQ(m.kind, co::SdoKind::upload_response);
  EXPECT_EQ(m.size, 2);
  EXPECT_EQ(m.value, 0x0237u);

  // Download 4 bytes: 23 7A 60 00 ...
  ASSERT_EQ(co::encode_sdo_request(co::sdo_write(2, 0x607A, 0, 4, 0x11223344), f), co::Status::ok);
  EXPECT_EQ(f.data[0], 0x23);
  ASSERT_EQ(co::decode_sdo_request(f, m), co::Status::ok);
  EXPECT_EQ(m.kind, co::SdoKind::download_request);
  EXPECT_EQ(m.size, 4);
  EXPECT_EQ(m.value, 0x11223344u);
  // 1 byte: 2F.
  ASSERT_EQ(co::encode_sdo_request(co::sdo_write(2, 0x6060, 0, 1, 8), f), co::Status::ok);
  EXPECT_EQ(f.data[0], 0x2F);

  // Download response: 60 7A 60 00.
  ASSERT_EQ(co::encode_sdo_response({co::SdoKind::download_response, 2, 0x607A, 0, 0, 0}, f),
            co::Status::ok);
  EXPECT_EQ(f, make(0x582, {0x60, 0x7A, 0x60, 0x00, 0, 0, 0, 0}));

  // Abort: 80 41 60 00 02 00 01 06 (read only).
  ASSERT_EQ(co::encode_sdo_response(co::sdo_abort(2, 0x6041, 0, co::SdoAbort::read_only), f),
            co::Status::ok);
  EXPECT_EQ(f, make(0x582, {0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06}));
  ASSERT_EQ(co::decode_sdo_response(f, m), co::Status::ok);
  EXPECT_EQ(m.kind, co::SdoKind::abort);
  EXPECT_EQ(static_cast<co::SdoAbort>(m.value), co::SdoAbort::read_only);

  EXPECT_EQ(co::encode_sdo_request(co::sdo_write(2, 0x607A, 0, 5, 0), f), co::Status::wrong_length);
  EXPECT_EQ(co::encode_sdo_request(co::sdo_read(0, 0x6041, 0), f), co::Status::bad_node);
}

TEST(CanopenCodec, SdoMalformedFramesAreRejected) {
  co::SdoMessage m;
  EXPECT_EQ(co::decode_sdo_request(make(0x602, {0x40, 0x41, 0x60}), m), co::Status::wrong_length);
  EXPECT_EQ(co::decode_sdo_request(make(0x582, {0x40, 0x41, 0x60, 0, 0, 0, 0, 0}), m),
            co::Status::wrong_cob_id);
  EXPECT_EQ(co::decode_sdo_request(make(0x602, {0xE0, 0x41, 0x60, 0, 0, 0, 0, 0}), m),
            co::Status::bad_command);
  EXPECT_EQ(co::decode_sdo_request(make(0x602, {0x21, 0x41, 0x60, 0, 0, 0, 0, 0}), m),
            co::Status::unsupported);  // segmented download initiate
  EXPECT_EQ(co::decode_sdo_response(make(0x582, {0x41, 0x08, 0x10, 0, 20, 0, 0, 0}), m),
            co::Status::unsupported);  // segmented upload response
  EXPECT_EQ(co::decode_sdo_response(make(0x582, {0x61, 0x41, 0x60, 0, 0, 0, 0, 0}), m),
            co::Status::bad_command);
  Frame rtr = make(0x602, {0x40, 0x41, 0x60, 0, 0, 0, 0, 0});
  rtr.flags = kr210::can_backend::kFlagRtr;
  EXPECT_EQ(co::decode_sdo_request(rtr, m), co::Status::not_data_frame);
}

// Every decoder on random frames never reads past len: bytes past len are poisoned and must not
// change the result.
TEST(CanopenCodec, RandomFramesIgnoreBytesPastLen) {
  std::mt19937 rng(12345);
  co::PdoMapping map;
  (void)map.add(0x6041, 0, 16);
  (void)map.add(0x6064, 0, 32);
  for (int n = 0; n < 20000; ++n) {
    Frame a;
    a.id = (rng() % 2 == 0) ? rng() % 0x800 : (0x080u * (rng() % 16) + rng() % 4);
    a.len = static_cast<std::uint8_t>(rng() % 9);
    a.flags = static_cast<std::uint8_t>(rng() % 4 == 0 ? rng() % 64 : 0);
    for (auto& b : a.data) {
      b = static_cast<std::uint8_t>(rng());
    }
    Frame b = a;
    for (std::size_t i = a.len; i < b.data.size(); ++i) {
      b.data[i] = static_cast<std::uint8_t>(~a.data[i]);
    }
    co::NmtMessage n1, n2;
    EXPECT_EQ(co::decode_nmt(a, n1), co::decode_nmt(b, n2));
    std::uint8_t c1 = 0, c2 = 0;
    EXPECT_EQ(co::decode_sync(a, c1), co::decode_sync(b, c2));
    EXPECT_EQ(c1, c2);
    co::Heartbeat h1, h2;
    EXPECT_EQ(co::decode_heartbeat(a, h1), co::decode_heartbeat(b, h2));
    co::Emcy e1, e2;
    EXPECT_EQ(co::decode_emcy(a, e1), co::decode_emcy(b, e2));
    co::SdoMessage s1, s2;
    const co::Status st1 = co::decode_sdo_request(a, s1);
    EXPECT_EQ(st1, co::decode_sdo_request(b, s2));
    if (st1 == co::Status::ok) {
      EXPECT_EQ(s1.value, s2.value);
    }
    EXPECT_EQ(co::decode_sdo_response(a, s1), co::decode_sdo_response(b, s2));
    co::PdoValues v1{}, v2{};
    EXPECT_EQ(co::decode_pdo(a, a.id, map, v1), co::decode_pdo(b, b.id, map, v2));
    EXPECT_EQ(v1, v2);
  }
}

TEST(CanopenCodec, CyclicEncodeDecodeDoesNotAllocate) {
  co::PdoMapping map;
  ASSERT_TRUE(map.add(0x6040, 0, 16));
  ASSERT_TRUE(map.add(0x607A, 0, 32));
  co::PdoValues v{};
  Frame f;
  std::uint64_t sum = 0;
  kr210::testing::AllocGuard guard;
  for (int i = 0; i < 1000; ++i) {
    v[1] = static_cast<std::uint64_t>(i);
    (void)co::encode_sync(0, f);
    (void)co::encode_pdo(0x201, map, v, false, f);
    co::PdoValues out{};
    (void)co::decode_pdo(f, 0x201, map, out);
    sum += out[1];
    co::SdoMessage m;
    (void)co::encode_sdo_request(co::sdo_read(1, 0x6041, 0), f);
    (void)co::decode_sdo_request(f, m);
    co::Heartbeat hb;
    (void)co::encode_heartbeat(1, co::NmtState::operational, f);
    (void)co::decode_heartbeat(f, hb);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(sum, 999u * 1000u / 2u);
}
