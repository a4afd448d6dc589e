// RsiHardware's cycle (wait_cycle, read, write) on 127.0.0.1 with the test as the KRC: replies
// echo the IPOC with AK relative to the first ASPos, nothing allocates on the cycle, and a
// malformed packet is answered with the last correction.
#include "alloc_guard.hpp"
#include "kr210/rsi_backend/rsi.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>
#include <thread>

namespace kr210::rsi {
namespace {

class FakeKrc {
 public:
  explicit FakeKrc(int port) : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    to_.sin_family = AF_INET;
    to_.sin_port = htons(static_cast<std::uint16_t>(port));
    to_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    sockaddr_in local{};
    local.sin_family = AF_INET;
    local.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof local), 0);
  }
  ~FakeKrc() { ::close(fd_); }
  FakeKrc(const FakeKrc&) = delete;
  FakeKrc& operator=(const FakeKrc&) = delete;

  void send_text(const std::string& text) {
    (void)::sendto(fd_, text.data(), text.size(), 0, reinterpret_cast<sockaddr*>(&to_), sizeof to_);
  }
  void send(std::uint64_t ipoc, const Axes& aspos) {
    RobPacket p;
    p.has_aipos = p.has_aspos = p.has_delay = true;
    p.aipos_deg = aspos;
    p.aspos_deg = aspos;
    p.ipoc = ipoc;
    std::array<char, 1024> b{};
    send_text(std::string(b.data(), write_rob(b, p)));
  }
  /// The next reply within 1 s.
  bool reply(SenPacket& out) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 1000) <= 0) {
      return false;
    }
    std::array<char, 1024> b{};
    const ssize_t n = ::recv(fd_, b.data(), b.size(), 0);
    return n > 0 && parse_sen(std::string_view(b.data(), static_cast<std::size_t>(n)), out) ==
                        ParseError::none;
  }

 private:
  int fd_;
  sockaddr_in to_{};
};

TEST(RsiHardware, CycleEchoesIpocWithoutAllocating) {
  config::RsiConfig c;
  c.listen_address = "127.0.0.1";
  c.listen_port = 0;
  RsiHardware hw(c);
  ASSERT_TRUE(hw.configure().ok);
  FakeKrc krc(hw.bound_port());
  const Axes home{0, -90, 90, 0, 0, 0};
  std::thread first([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    krc.send(100, home);
  });
  const bool active = hw.activate().ok;
  first.join();
  ASSERT_TRUE(active);
  SenPacket s;
  ASSERT_TRUE(krc.reply(s));  // activate answers the first packet at once
  EXPECT_EQ(s.ipoc, 100U);
  EXPECT_STREQ(s.type.data(), "KR210CTL");
  // The first loop cycle takes over from the set-up thread (which answers whatever comes
  // before: the packet is sent once the handover has begun).
  std::thread second([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    krc.send(104, home);
  });
  std::int64_t begin = 0;
  const bool took_over = hw.wait_cycle(hal::Duration{1'000'000'000}, begin);
  second.join();
  ASSERT_TRUE(took_over);
  ASSERT_EQ(hw.read(hal::Duration{0}, hal::Duration{4'000'000}), hal::ReturnType::ok);
  ASSERT_EQ(hw.write(hal::Duration{0}, hal::Duration{4'000'000}), hal::ReturnType::ok);
  ASSERT_TRUE(krc.reply(s));
  EXPECT_EQ(s.ipoc, 104U);
  std::size_t allocations = 0;
  for (std::uint64_t i = 0; i < 50; ++i) {
    const std::uint64_t ipoc = 108 + 4 * i;
    krc.send(ipoc, home);
    hw.command().position_rad[1] = 0.001 * static_cast<double>(i);  // joint_2 = A2 - (-90)
    {
      const testing::AllocGuard guard;
      const bool ready = hw.wait_cycle(hal::Duration{1'000'000'000}, begin);
      const auto r = hw.read(hal::Duration{0}, hal::Duration{4'000'000});
      const auto w = hw.write(hal::Duration{0}, hal::Duration{4'000'000});
      allocations += guard.allocations();
      ASSERT_TRUE(ready && r == hal::ReturnType::ok && w == hal::ReturnType::ok);
    }
    ASSERT_TRUE(krc.reply(s));
    EXPECT_EQ(s.ipoc, ipoc);
    EXPECT_NEAR(s.ak_deg[1], 0.001 * static_cast<double>(i) * 180.0 / 3.141592653589793, 1e-4);
  }
  EXPECT_EQ(allocations, 0U);
  // A malformed packet with a readable IPOC: counted, answered with the last correction.
  const double last = s.ak_deg[1];
  krc.send_text("<Rob TYPE=\"KUKA\"><AIPos A1=\"x\"/><IPOC>999</IPOC></Rob>");
  hw.command().position_rad[1] = 0.2;  // not sent: there is no feedback this cycle
  ASSERT_TRUE(hw.wait_cycle(hal::Duration{1'000'000'000}, begin));
  EXPECT_EQ(hw.read(hal::Duration{0}, hal::Duration{4'000'000}), hal::ReturnType::ok);
  EXPECT_EQ(hw.write(hal::Duration{0}, hal::Duration{4'000'000}), hal::ReturnType::ok);
  ASSERT_TRUE(krc.reply(s));
  EXPECT_EQ(s.ipoc, 999U);
  EXPECT_DOUBLE_EQ(s.ak_deg[1], last);
  EXPECT_EQ(hw.counters().malformed, 1U);
  // deactivate ends the correction phase on the next packet.
  std::thread next([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    krc.send(1003, home);
  });
  EXPECT_TRUE(hw.deactivate().ok);
  next.join();
  ASSERT_TRUE(krc.reply(s));
  EXPECT_TRUE(s.stop);
  EXPECT_EQ(s.ipoc, 1003U);
}

}  // namespace
}  // namespace kr210::rsi
