// The RSI backend clocking the controller against the emulated KR C4 (run_krc), on 127.0.0.1:
// PTP and LIN at 4 and 12 ms end on target in the emulator's AIPos; injected loss, jitter,
// duplicates and malformed packets are counted; silence latches rsi_silent; a correction beyond
// AXISCORR is refused before it is sent. Suite *Timing (label timing): real time on two threads.
#include "kr210/control/controller.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/rsi_backend/rsi.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>
#include <pthread.h>

#include <chrono>
#include <cstring>
#include <future>
#include <numbers>
#include <thread>

namespace kr210::rsi {
namespace {

using namespace std::chrono_literals;
constexpr double kDegToRad = std::numbers::pi / 180.0;

config::RsiConfig rsi_config(int cycle_ms) {
  config::RsiConfig c;
  c.listen_address = "127.0.0.1";
  c.listen_port = 0;  // any free port; the emulator is told which
  c.cycle_ms = cycle_ms;
  c.first_packet_timeout_s = 5.0;
  c.silence_timeout_s = 0.03;
  return c;
}

config::ControllerConfig controller_config(int cycle_ms) {
  config::ControllerConfig c = testing::shipped::controller_config();
  c.rate_hz = 1000.0 / cycle_ms;
  // Best effort, as shipped: SCHED_FIFO where granted (logged and carried on where refused), so
  // a busy machine does not stall the answering thread; no mlockall beside other tests.
  c.realtime.lock_memory = false;
  return c;
}

/// The emulated KRC on its own thread, and the backend and controller it drives.
class Rig {
 public:
  Rig(int cycle_ms, config::RsiConfig rsi, KrcRunOptions run)
      : rsi_(std::move(rsi)),
        hw_(rsi_),
        cfg_(controller_config(cycle_ms)),
        controller_(testing::shipped::robot(), cfg_, hw_) {
    controller_.configure();  // binds the backend's socket
    run.target_address = "127.0.0.1";
    run.target_port = hw_.bound_port();
    run.krc.cycle_ms = cycle_ms;
    krc_ = std::async(std::launch::async, [run, this] {
      sched_param p{};
      p.sched_priority = 90;  // the KRC is a real-time system; best effort here
      (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
      return run_krc(run, quit_);
    });
    controller_.activate();
    controller_.start_realtime();
  }
  ~Rig() {
    quit_.store(true);
    try {
      controller_.shutdown(5.0);
    } catch (...) {
    }
    if (krc_.valid()) {
      krc_.wait();
    }
  }
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;

  /// Runs the sequence (planned from the command) and waits until it ended.
  void run(motion::MotionSequence& seq, double speed) {
    const auto s = controller_.status();
    ASSERT_TRUE(seq.plan(testing::shipped::robot().model, s.q_cmd, speed, cfg_.period_s()).ok());
    const auto id = controller_.submit(seq);
    ASSERT_TRUE(id.ok());
    const auto until = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < until) {
      const auto st = controller_.status();
      if (st.last_finished_id >= id.id && st.at_rest()) {
        return;
      }
      std::this_thread::sleep_for(5ms);
    }
    FAIL() << "the motion did not end";
  }
  /// Stops the controller (<Stop>1</Stop> ends the emulated RSI) and returns the emulator.
  KrcModel finish() {
    controller_.shutdown(5.0);
    if (krc_.wait_for(3s) != std::future_status::ready) {
      quit_.store(true);
    }
    return krc_.get();
  }
  control::Controller& controller() { return controller_; }
  RsiHardware& hw() { return hw_; }

 private:
  config::RsiConfig rsi_;
  RsiHardware hw_;
  config::ControllerConfig cfg_;
  control::Controller controller_;
  std::atomic<bool> quit_{false};
  std::future<KrcModel> krc_;
};

hal::JointVector target_a() {
  hal::JointVector q;
  q << 0.3, 0.2, -0.3, 0.4, -0.3, 0.5;
  return q;
}

void expect_on_target(const KrcModel& krc, const config::RsiConfig& rsi,
                      const hal::JointVector& q) {
  const Axes want = joints_to_kuka(rsi.axes, q);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(krc.aipos()[i], want[i], 1e-3) << "A" << i + 1;
  }
}

void ptp_and_lin(int cycle_ms) {
  const config::RsiConfig rsi = rsi_config(cycle_ms);
  Rig rig(cycle_ms, rsi, KrcRunOptions{});
  motion::MotionSequence seq;
  seq.add_ptp(target_a(), motion::Phase::user_motion);
  rig.run(seq, 0.3);
  std::this_thread::sleep_for(200ms);  // the servo lag settles
  // LIN 10 cm along x from there.
  const auto& model = testing::shipped::robot().model;
  kinematics::Pose pose = kinematics::forward(model, rig.controller().status().q_cmd);
  pose.translation().x() += 0.1;
  motion::MotionSequence lin;
  lin.add_lin(pose, motion::Phase::user_motion);
  rig.run(lin, 0.3);
  const hal::JointVector end = lin.end_q();
  std::this_thread::sleep_for(200ms);
  const auto stats = rig.controller().statistics();
  EXPECT_TRUE(stats.paced);
  EXPECT_GT(stats.interval.count, 100U);
  EXPECT_NEAR(stats.interval.p50_us, cycle_ms * 1000.0, 500.0);
  EXPECT_FALSE(rig.controller().status().fault.latched())
      << rig.controller().status().fault.message.data();
  const KrcModel krc = rig.finish();
  EXPECT_EQ(krc.stopped(), KrcStop::stop_requested) << krc.stop_message();
  expect_on_target(krc, rsi, end);
  // Round the end: the emulator ended at the command (its FK is the LIN's pose).
  EXPECT_LT((kinematics::forward(model, end).translation() - pose.translation()).norm(), 1e-6);
}

TEST(RsiLoopTiming, PtpAndLinAt4msEndOnTarget) {
  ptp_and_lin(4);
}
TEST(RsiLoopTiming, PtpAndLinAt12msEndOnTarget) {
  ptp_and_lin(12);
}

TEST(RsiLoopTiming, InjectedLossJitterDuplicatesAndMalformedAreCounted) {
  KrcRunOptions run;
  run.loss_every = 50;
  run.duplicate_every = 41;
  run.malformed_every = 37;
  run.jitter_us = 300;
  run.seed = 7;
  const config::RsiConfig rsi = rsi_config(4);
  Rig rig(4, rsi, run);
  motion::MotionSequence seq;
  seq.add_ptp(target_a(), motion::Phase::user_motion);
  rig.run(seq, 0.3);
  std::this_thread::sleep_for(200ms);
  const RsiCounters pc = rig.hw().counters();
  const KrcModel krc = rig.finish();
  const KrcCounters& k = krc.counters();
  ASSERT_GT(k.lost, 5U);
  ASSERT_GT(k.malformed, 5U);
  ASSERT_GT(k.duplicated, 5U);
  EXPECT_EQ(pc.malformed, k.malformed);
  EXPECT_EQ(pc.duplicates, k.duplicated);
  EXPECT_GE(pc.missed, k.lost);  // each lost packet is a cycle without a reply
  EXPECT_GE(k.late, k.lost);     // and the KRC counts it late
  EXPECT_GE(pc.delay_increases, 1U);
  EXPECT_EQ(pc.krc_delay + 1 >= k.late, true);
  // Malformed packets were answered (with the last correction), in time.
  EXPECT_GE(k.malformed_answered * 2, k.malformed);  // most in time, even on a busy machine
  expect_on_target(krc, rsi, target_a());
}

TEST(RsiLoopTiming, SilenceLatchesRsiSilentAndStops) {
  KrcRunOptions run;
  run.silence_after = 150;  // 0.6 s, then the KRC stops sending
  const config::RsiConfig rsi = rsi_config(4);
  Rig rig(4, rsi, run);
  motion::MotionSequence seq;
  hal::JointVector far = target_a() * 2.0;
  seq.add_ptp(far, motion::Phase::user_motion);
  const auto s = rig.controller().status();
  ASSERT_TRUE(seq.plan(testing::shipped::robot().model, s.q_cmd, 0.1, 0.004).ok());
  ASSERT_TRUE(rig.controller().submit(seq).ok());
  const auto until = std::chrono::steady_clock::now() + 5s;
  control::ControllerStatus st;
  while (std::chrono::steady_clock::now() < until) {
    st = rig.controller().status();
    if (st.fault.latched() && st.at_rest()) {
      break;
    }
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(st.fault.latched());
  EXPECT_EQ(st.fault.reason, control::FaultReason::backend_read_error);
  EXPECT_NE(std::strstr(st.fault.message.data(), "rsi_silent"), nullptr) << st.fault.message.data();
  EXPECT_TRUE(st.at_rest());
  const KrcModel krc = rig.finish();
  EXPECT_EQ(krc.stopped(), KrcStop::silence);
}

TEST(RsiLoopTiming, CorrectionBeyondAxiscorrIsRefusedBeforeSending) {
  config::RsiConfig rsi = rsi_config(4);
  rsi.axiscorr_lower_deg[0] = -10.0;  // A1 may move 10 deg either way from the start
  rsi.axiscorr_upper_deg[0] = 10.0;
  KrcRunOptions run;
  run.krc.axiscorr_lower_deg[0] = -10.0;
  run.krc.axiscorr_upper_deg[0] = 10.0;
  run.krc.axiscorrmon_max_deg[0] = 10.5;  // a correction past it would stop the KRC
  Rig rig(4, rsi, run);
  hal::JointVector q = hal::JointVector::Zero();
  q[0] = -20.0 * kDegToRad;  // A1 = +20 deg
  motion::MotionSequence seq;
  seq.add_ptp(q, motion::Phase::user_motion);
  const auto s = rig.controller().status();
  ASSERT_TRUE(seq.plan(testing::shipped::robot().model, s.q_cmd, 0.3, 0.004).ok());
  ASSERT_TRUE(rig.controller().submit(seq).ok());
  const auto until = std::chrono::steady_clock::now() + 5s;
  control::ControllerStatus st;
  while (std::chrono::steady_clock::now() < until) {
    st = rig.controller().status();
    if (st.fault.latched() && st.at_rest()) {
      break;
    }
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(st.fault.latched());
  EXPECT_EQ(st.fault.reason, control::FaultReason::backend_write_error);
  EXPECT_NE(std::strstr(st.fault.message.data(), "rsi_axiscorr: A1"), nullptr)
      << st.fault.message.data();
  EXPECT_GE(rig.hw().counters().refused, 1U);
  const KrcModel krc = rig.finish();
  EXPECT_NE(krc.stopped(), KrcStop::axiscorrmon) << krc.stop_message();
  EXPECT_LE(krc.counters().max_abs_ak_deg, 10.0 + 1e-4);
  EXPECT_GT(krc.counters().max_abs_ak_deg, 9.0);  // it did get there
}

}  // namespace
}  // namespace kr210::rsi
