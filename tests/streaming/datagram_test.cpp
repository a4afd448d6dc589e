// The datagram layout: known bytes, round trips, every refusal, and random bytes.
#include "kr210/streaming/datagram.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

namespace kr210::streaming {
namespace {

Target sample_target() {
  Target t;
  t.type = TargetType::cartesian;
  t.sequence = 0x01020304u;
  t.sender_time_ns = 0x1122334455667788ull;
  t.value = {2.1, -0.25, 1.5, 0.0, 0.1, -3.0};
  return t;
}

std::array<std::uint8_t, kTargetSize> encoded(const Target& t) {
  std::array<std::uint8_t, kTargetSize> b{};
  encode_target(t, b);
  return b;
}

// Re-seals a modified datagram so that only the field under test is wrong.
void reseal(std::array<std::uint8_t, kTargetSize>& b) {
  const std::uint32_t c = crc32(std::span<const std::uint8_t>(b.data(), kTargetSize - 4));
  for (int i = 0; i < 4; ++i) {
    b[kTargetSize - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (8 * i));
  }
}

TEST(Datagram, Crc32CheckValue) {
  const char* text = "123456789";
  EXPECT_EQ(crc32(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text), 9)),
            0xCBF43926u);
  EXPECT_EQ(crc32({}), 0u);
}

TEST(Datagram, TargetLayoutIsLittleEndianAtDocumentedOffsets) {
  const auto b = encoded(sample_target());
  EXPECT_EQ(b[0], 'K');
  EXPECT_EQ(b[1], '2');
  EXPECT_EQ(b[2], 'R');
  EXPECT_EQ(b[3], 'T');
  EXPECT_EQ(b[4], 1);  // version
  EXPECT_EQ(b[5], 0);
  EXPECT_EQ(b[6], 80);  // size
  EXPECT_EQ(b[7], 0);
  EXPECT_EQ(b[8], 2);  // Cartesian
  EXPECT_EQ(b[9], 0);
  EXPECT_EQ(b[12], 0x04);  // sequence, low byte first
  EXPECT_EQ(b[15], 0x01);
  EXPECT_EQ(b[16], 0x88);  // sender time
  EXPECT_EQ(b[23], 0x11);
  double x = 0.0;
  std::memcpy(&x, &b[24], 8);  // this test host is little-endian (x86-64)
  EXPECT_EQ(x, 2.1);
  double yaw = 0.0;
  std::memcpy(&yaw, &b[64], 8);
  EXPECT_EQ(yaw, -3.0);
}

TEST(Datagram, TargetRoundTrip) {
  Target t = sample_target();
  t.final_target = true;
  t.type = TargetType::joint;
  Target back;
  ASSERT_EQ(decode_target(encoded(t), back), DecodeStatus::ok);
  EXPECT_EQ(back.type, TargetType::joint);
  EXPECT_TRUE(back.final_target);
  EXPECT_EQ(back.sequence, t.sequence);
  EXPECT_EQ(back.sender_time_ns, t.sender_time_ns);
  EXPECT_EQ(back.value, t.value);
}

TEST(Datagram, EveryMalformationIsNamed) {
  const auto good = encoded(sample_target());
  Target out;
  out.sequence = 77;
  // Length.
  EXPECT_EQ(decode_target(std::span<const std::uint8_t>(good.data(), 79), out),
            DecodeStatus::wrong_size);
  std::vector<std::uint8_t> longer(good.begin(), good.end());
  longer.push_back(0);
  EXPECT_EQ(decode_target(longer, out), DecodeStatus::wrong_size);
  EXPECT_EQ(decode_target({}, out), DecodeStatus::wrong_size);
  auto b = good;
  b[0] ^= 1;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_magic);
  b = good;
  b[4] = 2;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_version);
  b = good;
  b[6] = 81;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_size_field);
  b = good;
  b[30] ^= 0x10;  // a value bit, CRC not updated
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_crc);
  b = good;
  b[8] = 4;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_type);
  b[8] = 0;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_type);
  b = good;
  b[9] = 0x02;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_flags);
  b = good;
  b[11] = 1;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_flags);
  b = good;
  b[73] = 1;
  reseal(b);
  EXPECT_EQ(decode_target(b, out), DecodeStatus::bad_flags);
  Target nan = sample_target();
  nan.value[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(decode_target(encoded(nan), out), DecodeStatus::not_finite);
  nan.value[4] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(decode_target(encoded(nan), out), DecodeStatus::not_finite);
  EXPECT_EQ(out.sequence, 77u) << "a refused datagram must not touch the output";
}

TEST(Datagram, StateRoundTrip) {
  StateReply s;
  s.plane = PlaneMode::released;
  s.safety = 2;
  s.fault = 15;
  s.sequence = 99;
  s.cycle = 123456789012ull;
  s.t_s = 12.5;
  for (std::size_t i = 0; i < 6; ++i) {
    s.q[i] = 0.1 * static_cast<double>(i);
    s.qd[i] = -0.2 * static_cast<double>(i);
    s.q_cmd[i] = 0.3 * static_cast<double>(i);
  }
  s.tcp_xyz = {2.0, 0.1, 1.9};
  s.tcp_rpy = {0.0, -0.5, 3.0};
  s.received = 5;
  s.dropped = 6;
  s.late = 7;
  std::array<std::uint8_t, kStateSize> b{};
  encode_state(s, b);
  EXPECT_EQ(b[8], kStateType);
  StateReply back;
  ASSERT_EQ(decode_state(b, back), DecodeStatus::ok);
  EXPECT_EQ(back.plane, PlaneMode::released);
  EXPECT_EQ(back.fault, 15);
  EXPECT_EQ(back.cycle, s.cycle);
  EXPECT_EQ(back.q_cmd, s.q_cmd);
  EXPECT_EQ(back.tcp_rpy, s.tcp_rpy);
  EXPECT_EQ(back.late, 7u);
  // A state datagram is not a target and the other way round.
  Target t;
  EXPECT_EQ(decode_target(b, t), DecodeStatus::wrong_size);
  b[9] = 9;
  EXPECT_EQ(decode_state(b, back), DecodeStatus::bad_crc);
}

TEST(Datagram, RandomBytesAreRefusedAndBitFlipsCaught) {
  std::mt19937 rng(19);
  std::uniform_int_distribution<int> byte(0, 255);
  Target out;
  int accepted = 0;
  for (int n = 0; n < 20000; ++n) {
    std::array<std::uint8_t, kTargetSize> b{};
    for (auto& x : b) {
      x = static_cast<std::uint8_t>(byte(rng));
    }
    accepted += decode_target(b, out) == DecodeStatus::ok ? 1 : 0;
  }
  EXPECT_EQ(accepted, 0);
  // Every single-bit flip of a valid datagram is refused (CRC-32 detects all of them).
  const auto good = encoded(sample_target());
  for (std::size_t bit = 0; bit < 8 * kTargetSize; ++bit) {
    auto b = good;
    b[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    EXPECT_NE(decode_target(b, out), DecodeStatus::ok) << "bit " << bit;
  }
}

}  // namespace
}  // namespace kr210::streaming
