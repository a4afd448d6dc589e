// The socket side on 127.0.0.1: the one peer, every drop counted by its kind, state replies, a
// stream over real sockets into the stepped loop, and (Timing) 100,000 malformed datagrams while
// the real-time loop follows a stream, against a quiet run of the same length.
#include "kr210/streaming/udp_plane.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "streaming_rig.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

namespace kr210::streaming {
namespace {

using test::home;
using test::kr210;

using namespace std::chrono_literals;

// A UDP socket bound to 127.0.0.1 on a free port.
class Client {
 public:
  Client() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    (void)::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    timeval tv{0, 200000};
    (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  ~Client() { ::close(fd_); }
  void send(const void* data, std::size_t size, std::uint16_t to_port) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(to_port);
    (void)::sendto(fd_, data, size, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  void send_target(const Target& t, std::uint16_t to_port) const {
    std::array<std::uint8_t, kTargetSize> b{};
    encode_target(t, b);
    send(b.data(), b.size(), to_port);
  }
  bool receive_state(StateReply& out) const {
    std::array<std::uint8_t, 512> b{};
    const ssize_t n = ::recv(fd_, b.data(), b.size(), 0);
    return n > 0 &&
           decode_state(std::span<const std::uint8_t>(b.data(), static_cast<std::size_t>(n)),
                        out) == DecodeStatus::ok;
  }
  [[nodiscard]] std::uint16_t port() const { return port_; }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

Target joint_target(const JointVector& q, std::uint32_t sequence) {
  Target t;
  t.type = TargetType::joint;
  t.sequence = sequence;
  t.sender_time_ns = static_cast<std::uint64_t>(control::monotonic_now_ns());
  for (int j = 0; j < 6; ++j) {
    t.value[static_cast<std::size_t>(j)] = q[j];
  }
  return t;
}

template <typename Predicate>
bool wait_for(Predicate&& done, std::chrono::milliseconds timeout = 3000ms) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) {
      return false;
    }
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

TEST(UdpPlane, EndpointParsing) {
  EXPECT_EQ(parse_endpoint("127.0.0.1:30201", true, "--rt-listen").port, 30201);
  EXPECT_EQ(parse_endpoint("localhost", false, "--rt-peer").port, 0);
  EXPECT_EQ(parse_endpoint("10.0.0.7:5000", false, "--rt-peer").host, "10.0.0.7");
  for (const char* bad : {"127.0.0.1", ":80", "127.0.0.1:x", "127.0.0.1:70000", "127.0.0.1:"}) {
    try {
      (void)parse_endpoint(bad, true, "--rt-listen");
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("--rt-listen"), std::string::npos) << e.what();
    }
  }
}

TEST(UdpPlane, BindFailureNamesTheAddress) {
  const auto robot = kr210();
  StreamHook hook(robot.model, {});
  PlaneConfig c;
  c.listen = {"127.0.0.1", 0};
  UdpPlane first(hook, c);
  c.listen.port = first.port();
  try {
    UdpPlane second(hook, c);
    FAIL() << "bound twice";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(first.port())), std::string::npos)
        << e.what();
  }
}

TEST(UdpPlane, OnePeerEveryDropCountedStateReplied) {
  const auto robot = kr210();
  StreamHook hook(robot.model, {});
  Client peer, stranger;
  PlaneConfig c;
  c.peer = {"127.0.0.1", peer.port()};
  UdpPlane plane(hook, c);
  plane.start();
  const std::uint16_t port = plane.port();

  Target query = joint_target(home(), 1);
  query.type = TargetType::query;
  peer.send_target(query, port);
  StateReply reply;
  ASSERT_TRUE(peer.receive_state(reply));
  EXPECT_EQ(reply.received, 0u);
  EXPECT_EQ(plane.status().counters.queries, 1u);
  peer.send_target(joint_target(home(), 2), port);
  ASSERT_TRUE(peer.receive_state(reply));
  EXPECT_EQ(reply.received, 1u);
  EXPECT_EQ(reply.plane, PlaneMode::waiting);  // no loop has run yet

  stranger.send_target(joint_target(home(), 3), port);  // another port of the same host
  std::vector<std::uint8_t> big(1500, 0x55);
  peer.send(big.data(), big.size(), port);
  std::array<std::uint8_t, kTargetSize> garbage{};
  garbage.fill(0xA5);
  peer.send(garbage.data(), garbage.size(), port);
  peer.send(garbage.data(), 7, port);
  peer.send_target(joint_target(home(), 2), port);  // a repeated sequence
  peer.send_target(joint_target(home(), 3), port);
  ASSERT_TRUE(wait_for([&] { return plane.status().counters.received == 2; }));
  ASSERT_TRUE(wait_for([&] { return plane.status().counters.late == 1; }));
  const PlaneCounters n = plane.status().counters;
  EXPECT_EQ(n.dropped_foreign, 1u);
  EXPECT_EQ(n.dropped_oversized, 1u);
  EXPECT_EQ(n.dropped_malformed, 2u);
  EXPECT_EQ(n.dropped, 4u);
  EXPECT_EQ(n.ring_full, 0u);
  EXPECT_EQ(n.replies, 3u);
  EXPECT_EQ(n.last_malformed, DecodeStatus::wrong_size);
  StateReply none;
  EXPECT_FALSE(stranger.receive_state(none)) << "a stranger must get no reply";
  // A peer silent for kSequenceResetNs may start its sequence again.
  std::this_thread::sleep_for(std::chrono::nanoseconds(kSequenceResetNs) + 50ms);
  peer.send_target(joint_target(home(), 1), port);
  ASSERT_TRUE(wait_for([&] { return plane.status().counters.received == 3; }));
  EXPECT_EQ(plane.status().counters.late, 1u);
  plane.stop();
}

TEST(UdpPlane, NoDatagramMovesTheSequenceWindowFarAhead) {
  const auto robot = kr210();
  StreamHook hook(robot.model, {});
  PlaneConfig c;
  c.peer = {"127.0.0.1", 0};
  UdpPlane plane(hook, c);  // handle() without the thread: the verdicts at chosen times
  sockaddr_in from{};
  from.sin_family = AF_INET;
  from.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  from.sin_port = htons(40000);
  const auto send = [&](const Target& t, std::int64_t now_ns) {
    std::array<std::uint8_t, kTargetSize> bytes{};
    encode_target(t, bytes);
    return plane.handle(bytes, bytes.size(), from, now_ns);
  };
  constexpr std::int64_t kMs = 1'000'000;
  std::uint32_t seq = 100;
  std::int64_t t = 1000 * kMs;
  EXPECT_EQ(send(joint_target(home(), seq), t), Verdict::received);
  // A forged state query and a forged target 2^30 ahead: dropped, the window stays.
  Target query = joint_target(home(), seq + (1U << 30));
  query.type = TargetType::query;
  EXPECT_EQ(send(query, t + kMs), Verdict::late);
  EXPECT_EQ(send(joint_target(home(), seq + (1U << 30)), t + 2 * kMs), Verdict::late);
  EXPECT_EQ(send(joint_target(home(), seq + 1000), t + 3 * kMs), Verdict::late);
  // The genuine stream goes on (250 Hz), a lost datagram or two included.
  for (int i = 0; i < 20; ++i) {
    t += 4 * kMs;
    seq += i % 5 == 4 ? 3 : 1;
    EXPECT_EQ(send(joint_target(home(), seq), t), Verdict::received) << i;
  }
  // A query inside the window is answered, and does not move it either.
  query = joint_target(home(), seq + 2);
  query.type = TargetType::query;
  EXPECT_EQ(send(query, t + kMs), Verdict::query);
  EXPECT_EQ(send(joint_target(home(), seq + 1), t + 4 * kMs), Verdict::received);
  EXPECT_EQ(plane.status().counters.late, 3u);
}

TEST(UdpPlane, StreamOverTheSocketMovesTheSteppedLoop) {
  const auto robot = kr210();
  config::ControllerConfig cc;
  cc.backend = "loopback";
  cc.telemetry.enabled = false;
  hal::LoopbackHardware hw(home());
  StreamHook hook(robot.model, {});  // outlives the controller, whose shutdown still runs it
  control::Controller controller(robot, cc, hw);
  controller.set_cycle_hook(&hook);
  controller.configure();
  controller.activate();
  Client peer;
  PlaneConfig c;
  c.peer = {"127.0.0.1", 0};  // any port of 127.0.0.1
  UdpPlane plane(hook, c);
  plane.start();
  JointVector goal = home();
  goal[0] += 0.3;
  std::uint32_t seq = 0;
  StateReply reply;
  for (int i = 0; i < 3000; ++i) {
    if (i % 4 == 0) {
      peer.send_target(joint_target(goal, ++seq), plane.port());
      ASSERT_TRUE(peer.receive_state(reply));  // the receiver has queued it by now
    }
    ASSERT_TRUE(controller.step());
  }
  EXPECT_LT((controller.status().q_cmd - goal).norm(), 1e-9);
  EXPECT_EQ(reply.plane, PlaneMode::streaming);
  EXPECT_NEAR(reply.q[0], goal[0], 1e-9);
  const kinematics::Pose tcp = kinematics::forward(robot.model, controller.status().q);
  EXPECT_NEAR(reply.tcp_xyz[1], tcp.translation().y(), 1e-6);
  plane.stop();
}

// Datagrams that arrive while no controller runs (serve disabled) wait in the ring; at the next
// enable they are dropped as stale, never followed: 100 enables, each after 5 such datagrams to a
// reachable goal, and the arm does not move. Then a datagram after an enable does move it (the
// check can fail).
TEST(UdpPlane, DatagramsBeforeTheEnableDoNotMoveTheArm) {
  const auto robot = kr210();
  config::ControllerConfig cc;
  cc.backend = "loopback";
  cc.telemetry.enabled = false;
  hal::LoopbackHardware hw(home());
  StreamHook hook(robot.model, {});  // lives across the enables, as serve's real-time plane
  Client peer;
  PlaneConfig c;
  c.peer = {"127.0.0.1", 0};
  UdpPlane plane(hook, c);
  plane.start();
  JointVector goal = home();
  goal[5] += 0.4;
  std::uint32_t seq = 0;
  StateReply reply;
  std::uint64_t stale_before = 0;
  for (int run = 0; run < 100; ++run) {
    for (int i = 0; i < 5; ++i) {
      peer.send_target(joint_target(goal, ++seq), plane.port());
      ASSERT_TRUE(peer.receive_state(reply));  // queued in the ring by now
    }
    control::Controller controller(robot, cc, hw);
    controller.set_cycle_hook(&hook);
    controller.configure();
    controller.activate();
    for (int i = 0; i < 200; ++i) {
      ASSERT_TRUE(controller.step());
    }
    ASSERT_EQ((controller.status().q_cmd - home()).cwiseAbs().maxCoeff(), 0.0)
        << "run " << run << ": a target received before the enable moved the arm";
    const LoopSideState s = hook.snapshot();
    EXPECT_EQ(s.streams, 0U) << "run " << run;
    EXPECT_EQ(s.stale, stale_before + 5) << "run " << run;
    stale_before = s.stale;
    controller.shutdown();
  }
  // The same datagram after the enable starts a stream and moves the arm there.
  control::Controller controller(robot, cc, hw);
  controller.set_cycle_hook(&hook);
  controller.configure();
  controller.activate();
  ASSERT_TRUE(controller.step());
  for (int i = 0; i < 3000; ++i) {
    if (i % 4 == 0) {
      peer.send_target(joint_target(goal, ++seq), plane.port());
      ASSERT_TRUE(peer.receive_state(reply));
    }
    ASSERT_TRUE(controller.step());
  }
  EXPECT_LT((controller.status().q_cmd - goal).norm(), 1e-9);
  EXPECT_EQ(hook.snapshot().streams, 1U);
  controller.shutdown();
  plane.stop();
}

// 100,000 malformed datagrams from the peer's own address (they pass the peer filter and reach
// the decoder: the costly case) while the 1 kHz real-time loop follows a 250 Hz stream; the
// overruns and compute time of that window against an equally long quiet window just before.
TEST(UdpPlaneTiming, MalformedFloodLeavesTheLoopAsAQuietRun) {
  const auto robot = kr210();
  config::ControllerConfig cc;
  cc.backend = "loopback";
  cc.telemetry.enabled = false;
  cc.rate_hz = 1000.0;
  hal::LoopbackHardware hw(home());
  // The sender thread of this test oversleeps by tens of ms on a loaded VM: a timeout that
  // measures the loop, not the sender's punctuality.
  StreamConfig patient;
  patient.timeout_cycles = 250;
  StreamHook hook(robot.model, patient);  // outlives the controller, whose shutdown runs it
  control::Controller controller(robot, cc, hw);
  controller.set_cycle_hook(&hook);
  controller.configure();
  controller.activate();
  Client peer;
  PlaneConfig c;
  c.peer = {"127.0.0.1", peer.port()};
  c.receive_buffer_bytes = 4 << 20;
  UdpPlane plane(hook, c);
  plane.start();
  controller.start_realtime();

  std::atomic<bool> streaming{true};
  std::thread stream([&] {
    std::uint32_t seq = 0;
    auto next = std::chrono::steady_clock::now();
    const auto t0 = next;
    while (streaming.load()) {
      const double t = std::chrono::duration<double>(next - t0).count();
      JointVector q = home();
      q[0] += 0.2 * std::sin(t);
      peer.send_target(joint_target(q, ++seq), plane.port());
      next += 4ms;
      std::this_thread::sleep_until(next);
    }
  });
  ASSERT_TRUE(
      wait_for([&] { return controller.status().motion == control::MotionMode::streaming; }));

  auto window = [&](bool flood, double& seconds) {
    const control::StatsReport before = controller.statistics();
    const auto t0 = std::chrono::steady_clock::now();
    if (flood) {
      std::array<std::uint8_t, kTargetSize> bad{};
      encode_target(joint_target(home(), 1), bad);
      bad[40] ^= 0xFF;  // CRC mismatch: decoded up to the CRC check, then dropped
      for (int i = 0; i < 100000; ++i) {
        peer.send(bad.data(), bad.size(), plane.port());
        if (i % 200 == 199) {
          std::this_thread::sleep_for(1ms);  // stay within the socket buffer
        }
      }
    } else {
      std::this_thread::sleep_for(1500ms);
    }
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const control::StatsReport after = controller.statistics();
    return after.overruns - before.overruns;
  };
  double quiet_s = 0.0, flood_s = 0.0;
  const std::uint64_t quiet = window(false, quiet_s);
  const std::uint64_t flooded = window(true, flood_s);
  ASSERT_TRUE(wait_for([&] { return plane.status().counters.dropped_malformed == 100000; }, 5000ms))
      << plane.status().counters.dropped_malformed;
  streaming = false;
  stream.join();
  const control::ControllerStatus s = controller.status();
  const PlaneStatus ps = plane.status();
  std::printf(
      "quiet window %.2f s: %llu overruns; flood window %.2f s: %llu overruns; "
      "malformed dropped %llu, received %llu, compute p99 %.1f us\n",
      quiet_s, static_cast<unsigned long long>(quiet), flood_s,
      static_cast<unsigned long long>(flooded),
      static_cast<unsigned long long>(ps.counters.dropped_malformed),
      static_cast<unsigned long long>(ps.counters.received),
      controller.statistics().compute.p99_us);
  EXPECT_EQ(s.safety, control::SafetyState::ok) << s.fault.message.data();
  EXPECT_EQ(s.motion, control::MotionMode::streaming);
  EXPECT_EQ(ps.loop.timeouts, 0u);
  // Overruns per second of the flood window within those of the quiet window plus the jitter
  // this shared VM shows anyway (a few per second).
  EXPECT_LE(static_cast<double>(flooded) / flood_s,
            2.0 * static_cast<double>(quiet) / quiet_s + 3.0);
  controller.shutdown();
  plane.stop();
}

}  // namespace
}  // namespace kr210::streaming
