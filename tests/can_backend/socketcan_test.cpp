// SocketCan: the kernel socket path. Suites ending in Vcan need a kernel with vcan and an
// interface vcan0 with mtu 72 (tools/vcan-tests runs them in the qemu guest); the others run
// anywhere.
#include "kr210/can_backend/socketcan.hpp"

#include "alloc_guard.hpp"
#include "vcan.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <random>
#include <string>
#include <vector>

namespace kr210::can_backend {
namespace {

using kr210::can_backend::test::vcan_name;

using namespace std::chrono_literals;

SocketCan open_or_fail(SocketCanOptions options) {
  auto opened = SocketCan::open(options);
  if (!opened) {
    throw std::runtime_error(opened.error);
  }
  return std::move(*opened.socket);
}

SocketCanOptions on_vcan() {
  SocketCanOptions o;
  o.interface = vcan_name();
  return o;
}

Frame make_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes,
                 std::uint8_t flags = 0) {
  Frame f;
  f.id = id;
  f.flags = flags;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (auto b : bytes) {
    f.data[i++] = b;
  }
  return f;
}

/// Receives until `count` data frames arrived or 2 s passed (error frames are collected apart).
std::vector<Frame> receive_frames(SocketCan& bus, std::size_t count,
                                  std::vector<Frame>* errors = nullptr,
                                  std::chrono::nanoseconds wait = 2s) {
  std::vector<Frame> got;
  const auto deadline = std::chrono::steady_clock::now() + wait;
  while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
    Frame f;
    std::chrono::nanoseconds stamp{};
    const RxResult r = bus.receive(f, stamp);
    if (r == RxResult::frame) {
      got.push_back(f);
    } else if (r == RxResult::error_frame) {
      if (errors != nullptr) {
        errors->push_back(f);
      }
    } else if (r == RxResult::none) {
      (void)bus.wait_readable(10ms);
    } else {
      ADD_FAILURE() << "receive failed, errno " << bus.last_errno();
      break;
    }
  }
  return got;
}

/// Drains what is pending now (after a short grace period for the loopback to deliver).
std::size_t drain(SocketCan& bus) {
  std::size_t n = 0;
  Frame f;
  std::chrono::nanoseconds stamp{};
  while (bus.wait_readable(50ms)) {
    while (bus.receive(f, stamp) != RxResult::none) {
      ++n;
    }
  }
  return n;
}

std::chrono::nanoseconds realtime() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return std::chrono::seconds(ts.tv_sec) + std::chrono::nanoseconds(ts.tv_nsec);
}

// ---- anywhere ---------------------------------------------------------------------------------

TEST(SocketCan, MissingInterfaceOrKernelSupportIsNamed) {
  SocketCanOptions o;
  o.interface = "kr210nope0";
  const auto opened = SocketCan::open(o);
  ASSERT_FALSE(opened);
  EXPECT_NE(opened.error.find("kr210nope0"), std::string::npos) << opened.error;
  // On this build machine the kernel has no AF_CAN; in the guest the interface is missing.
  const bool no_af_can = opened.error.find("no SocketCAN") != std::string::npos;
  const bool no_iface = opened.error.find("no such interface") != std::string::npos;
  EXPECT_TRUE(no_af_can || no_iface) << opened.error;
}

TEST(SocketCan, RejectsBadInterfaceNames) {
  SocketCanOptions o;
  o.interface = "";
  EXPECT_FALSE(SocketCan::open(o));
  o.interface = std::string(40, 'x');
  const auto opened = SocketCan::open(o);
  ASSERT_FALSE(opened);
  EXPECT_NE(opened.error.find("characters"), std::string::npos) << opened.error;
}

TEST(SocketCan, DecodesErrorFrameClasses) {
  Frame f;
  f.flags = kFlagErr;
  f.len = 8;
  f.id = bus_error_class::kBusOff;
  EXPECT_TRUE(decode_bus_error(f).bus_off);
  EXPECT_TRUE(decode_bus_error(f).severe());
  EXPECT_STREQ(describe_bus_error(f), "bus-off");

  f.id = bus_error_class::kController;
  f.data[1] = 0x20;  // tx passive
  EXPECT_FALSE(decode_bus_error(f).bus_off);
  EXPECT_TRUE(decode_bus_error(f).error_passive);
  EXPECT_STREQ(describe_bus_error(f), "error-passive");

  f.data[1] = 0x08;  // tx warning
  EXPECT_TRUE(decode_bus_error(f).error_warning);
  EXPECT_FALSE(decode_bus_error(f).severe());
  EXPECT_STREQ(describe_bus_error(f), "error-warning level");

  f.id = bus_error_class::kNoAck;
  f.data[1] = 0;
  EXPECT_TRUE(decode_bus_error(f).no_ack);

  Frame data_frame = make_frame(0x181, {1, 2});
  EXPECT_FALSE(decode_bus_error(data_frame).bus_off);
  EXPECT_STREQ(describe_bus_error(data_frame), "no error");
}

// ---- on a vcan --------------------------------------------------------------------------------

TEST(SocketCanVcan, OpensWithCanFdOnMtu72) {
  SocketCan bus = open_or_fail(on_vcan());
  EXPECT_EQ(bus.mtu(), 72);
  EXPECT_TRUE(bus.fd_enabled());
  EXPECT_EQ(bus.interface(), vcan_name());

  SocketCanOptions classic = on_vcan();
  classic.fd = false;
  SocketCan c = open_or_fail(classic);
  EXPECT_FALSE(c.fd_enabled());

  SocketCanOptions require = on_vcan();
  require.require_fd = true;
  EXPECT_TRUE(SocketCan::open(require));
}

TEST(SocketCanVcan, ClassicalFramesRoundTripWithKernelTimestamps) {
  SocketCan tx = open_or_fail(on_vcan());
  SocketCan rx = open_or_fail(on_vcan());
  const std::vector<Frame> sent = {
      make_frame(0x000, {0x01, 0x00}),                          // NMT start all
      make_frame(0x080, {}),                                    // SYNC
      make_frame(0x203, {0x0F, 0x00, 0x10, 0x20, 0x30, 0x40}),  // RPDO1
      make_frame(0x603, {0x2F, 0x60, 0x60, 0x00, 8, 0, 0, 0}),  // SDO write
      make_frame(0x1234567, {0xAA, 0xBB}, kFlagExt),            // 29-bit id
      make_frame(0x703, {}, kFlagRtr),                          // remote request
  };
  const auto before = realtime();
  for (const Frame& f : sent) {
    ASSERT_EQ(tx.send(f), TxResult::ok);
  }
  std::vector<Frame> got;
  std::vector<std::chrono::nanoseconds> stamps;
  const auto deadline = std::chrono::steady_clock::now() + 2s;
  while (got.size() < sent.size() && std::chrono::steady_clock::now() < deadline) {
    Frame f;
    std::chrono::nanoseconds stamp{};
    if (rx.receive(f, stamp) == RxResult::frame) {
      got.push_back(f);
      stamps.push_back(stamp);
    } else {
      (void)rx.wait_readable(10ms);
    }
  }
  const auto after = realtime();
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(got[i], sent[i]) << "frame " << i << " id 0x" << std::hex << got[i].id;
    EXPECT_GE(stamps[i], before);
    EXPECT_LE(stamps[i], after);
    if (i > 0) {
      EXPECT_GE(stamps[i], stamps[i - 1]);
    }
  }
  EXPECT_EQ(tx.counters().sent, sent.size());
  EXPECT_EQ(rx.counters().received, sent.size());
  EXPECT_EQ(rx.counters().dropped, 0u);
  // A socket does not receive its own frames.
  EXPECT_EQ(drain(tx), 0u);
}

TEST(SocketCanVcan, CanFdFramesRoundTripAndStayOffClassicalSockets) {
  SocketCan tx = open_or_fail(on_vcan());
  SocketCan rx = open_or_fail(on_vcan());
  SocketCanOptions classic = on_vcan();
  classic.fd = false;
  SocketCan rx_classic = open_or_fail(classic);

  std::mt19937 rng(42);
  std::vector<Frame> sent;
  for (std::uint8_t len : {0, 8, 12, 16, 20, 24, 32, 48, 64}) {
    Frame f;
    f.id = 0x180 + len;
    f.len = len;
    f.flags = static_cast<std::uint8_t>(kFlagFd | (len % 16 == 0 ? kFlagBrs : 0));
    for (std::size_t i = 0; i < len; ++i) {
      f.data[i] = static_cast<std::uint8_t>(rng());
    }
    sent.push_back(f);
  }
  for (const Frame& f : sent) {
    ASSERT_EQ(tx.send(f), TxResult::ok) << "len " << int(f.len);
  }
  const auto got = receive_frames(rx, sent.size());
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(got[i], sent[i]) << "len " << int(sent[i].len);
  }
  EXPECT_EQ(drain(rx_classic), 0u) << "the kernel must not hand FD frames to a classical socket";

  // A classical socket refuses to send FD, and nobody gets anything.
  EXPECT_EQ(rx_classic.send(sent.back()), TxResult::invalid);
  Frame bad_len = sent.back();
  bad_len.len = 13;  // not an FD length
  EXPECT_EQ(tx.send(bad_len), TxResult::invalid);
  Frame too_long = make_frame(0x181, {1, 2, 3, 4, 5, 6, 7, 8});
  too_long.len = 9;
  EXPECT_EQ(tx.send(too_long), TxResult::invalid);
  EXPECT_EQ(drain(rx), 0u);
}

TEST(SocketCanVcan, FiltersPassOnlyConfiguredCobIds) {
  SocketCan tx = open_or_fail(on_vcan());
  SocketCanOptions o = on_vcan();
  // TPDO1 of any node, and the heartbeat of node 3 only.
  o.filters = {{0x180, 0x780}, {0x703, 0x7FF}};
  SocketCan rx = open_or_fail(o);

  const std::vector<std::uint32_t> ids = {0x181, 0x201, 0x185, 0x701, 0x703, 0x080, 0x1FF, 0x603};
  for (std::uint32_t id : ids) {
    ASSERT_EQ(tx.send(make_frame(id, {0x05})), TxResult::ok);
  }
  // 29-bit frame whose low 11 bits match 0x181: must not pass an 11-bit filter.
  ASSERT_EQ(tx.send(make_frame(0x10000181, {0x05}, kFlagExt)), TxResult::ok);
  const auto got = receive_frames(rx, 4, nullptr, 1s);
  std::vector<std::uint32_t> got_ids;
  for (const Frame& f : got) {
    got_ids.push_back(f.id);
  }
  EXPECT_EQ(got_ids, (std::vector<std::uint32_t>{0x181, 0x185, 0x703, 0x1FF}));
  EXPECT_EQ(drain(rx), 0u);
}

TEST(SocketCanVcan, ErrorFramesAreReportedNotIgnored) {
  SocketCan injector = open_or_fail(on_vcan());
  SocketCan rx = open_or_fail(on_vcan());
  SocketCanOptions quiet = on_vcan();
  quiet.error_frames = false;
  SocketCan rx_quiet = open_or_fail(quiet);

  ASSERT_EQ(injector.inject_error_frame(bus_error_class::kBusOff, {}), TxResult::ok);
  ASSERT_EQ(injector.inject_error_frame(bus_error_class::kController, {0, 0x10, 0, 0, 0, 0, 0, 0}),
            TxResult::ok);
  ASSERT_EQ(injector.send(make_frame(0x181, {1})), TxResult::ok);

  std::vector<Frame> errors;
  const auto got = receive_frames(rx, 1, &errors);
  ASSERT_EQ(got.size(), 1u);
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_TRUE(is_error(errors[0]));
  EXPECT_TRUE(decode_bus_error(errors[0]).bus_off);
  EXPECT_STREQ(describe_bus_error(errors[0]), "bus-off");
  EXPECT_TRUE(decode_bus_error(errors[1]).error_passive);
  EXPECT_FALSE(decode_bus_error(errors[1]).bus_off);
  EXPECT_EQ(rx.counters().errors, 2u);
  EXPECT_EQ(rx.counters().received, 1u);

  std::vector<Frame> quiet_errors;
  const auto quiet_got = receive_frames(rx_quiet, 1, &quiet_errors);
  EXPECT_EQ(quiet_got.size(), 1u);
  EXPECT_TRUE(quiet_errors.empty());
}

TEST(SocketCanVcan, KernelQueueDropsAreCounted) {
  SocketCan tx = open_or_fail(on_vcan());
  SocketCanOptions small = on_vcan();
  small.receive_buffer_bytes = 4096;  // the kernel doubles it and keeps a floor: still small
  SocketCan rx = open_or_fail(small);
  constexpr std::size_t kSent = 5000;
  std::size_t ok = 0;
  for (std::size_t i = 0; i < kSent; ++i) {
    if (tx.send(make_frame(0x181, {static_cast<std::uint8_t>(i)})) == TxResult::ok) {
      ++ok;
    }
  }
  ASSERT_EQ(ok, kSent);
  std::size_t received = drain(rx);
  EXPECT_LT(received, kSent) << "a 5000-frame burst must overflow a small receive buffer";
  // The kernel reports a loss with the next frame queued after it (SO_RXQ_OVFL).
  ASSERT_EQ(tx.send(make_frame(0x182, {0xFF})), TxResult::ok);
  received += drain(rx);
  const auto c = rx.counters();
  EXPECT_EQ(c.received, received);
  EXPECT_GT(c.dropped, 0u);
  EXPECT_EQ(c.received + c.dropped, kSent + 1);
}

TEST(SocketCanVcan, SendAndReceiveDoNotAllocate) {
  SocketCan tx = open_or_fail(on_vcan());
  SocketCan rx = open_or_fail(on_vcan());
  Frame fd_frame;
  fd_frame.id = 0x182;
  fd_frame.len = 12;
  fd_frame.flags = kFlagFd | kFlagBrs;
  const Frame classic = make_frame(0x203, {1, 2, 3, 4, 5, 6});
  std::size_t got = 0;
  {
    testing::AllocGuard guard;
    for (int i = 0; i < 200; ++i) {
      EXPECT_EQ(tx.send(classic), TxResult::ok);
      EXPECT_EQ(tx.send(fd_frame), TxResult::ok);
      Frame f;
      std::chrono::nanoseconds stamp{};
      while (rx.receive(f, stamp) == RxResult::frame) {
        ++got;
      }
    }
    EXPECT_EQ(guard.allocations(), 0u);
  }
  got += drain(rx);
  EXPECT_EQ(got, 400u);
}

TEST(SocketCanVcan, MovedSocketKeepsWorking) {
  SocketCan tx = open_or_fail(on_vcan());
  SocketCan rx_first = open_or_fail(on_vcan());
  ASSERT_EQ(tx.send(make_frame(0x181, {1})), TxResult::ok);
  ASSERT_EQ(receive_frames(rx_first, 1).size(), 1u);
  SocketCan rx = std::move(rx_first);
  EXPECT_EQ(rx_first.native_handle(), -1);
  EXPECT_EQ(rx_first.send(make_frame(0x181, {1})), TxResult::invalid);
  ASSERT_EQ(tx.send(make_frame(0x181, {2})), TxResult::ok);
  const auto got = receive_frames(rx, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].data[0], 2);
  EXPECT_EQ(rx.counters().received, 2u);
}

}  // namespace
}  // namespace kr210::can_backend
