// Drive emulator, sans-I/O: a master-side script over frames brings a node to operation enabled,
// the position tracks the target, and each injected fault shows up as the right frames.
#include "kr210/can_backend/drive_emulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <vector>

#include "alloc_guard.hpp"

using namespace kr210::can_backend;
using namespace std::chrono_literals;
namespace co = canopen;

namespace {

constexpr auto kCycle = 4ms;

DriveEmulatorConfig shipped(int joint = 1) {
  return emulator_config(kr210::config::load_can_config(kr210::config::default_can_config_path()),
                         joint);
}

co::PdoMapping rpdo_map() {
  co::PdoMapping m;
  (void)m.add(0x6040, 0, 16);
  (void)m.add(0x607A, 0, 32);
  return m;
}
co::PdoMapping tpdo1_map() {
  co::PdoMapping m;
  (void)m.add(0x6041, 0, 16);
  (void)m.add(0x6064, 0, 32);
  return m;
}

struct Feedback {
  std::uint16_t statusword = 0;
  std::int32_t position = 0;
};

// The master side of one node, written against the codec only.
struct Harness {
  DriveEmulator drive;
  co::NodeId id;
  Duration now{0};
  std::vector<Frame> all;  // every frame the drive sent

  explicit Harness(const DriveEmulatorConfig& c) : drive(c), id(c.node) {}

  void send(const Frame& f) { drive.on_frame(f, now); }

  std::vector<Frame> collect() {
    std::vector<Frame> got;
    std::array<Frame, 8> buf;  // small on purpose: poll must keep the rest queued
    for (std::size_t n = drive.poll(now, buf); n > 0; n = drive.poll(now, buf)) {
      got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    }
    all.insert(all.end(), got.begin(), got.end());
    return got;
  }

  std::vector<Frame> advance(Duration dt) {
    now += dt;
    return collect();
  }

  void nmt(co::NmtCommand c) {
    Frame f;
    ASSERT_EQ(co::encode_nmt(c, id, f), co::Status::ok);
    send(f);
  }

  std::optional<co::SdoMessage> sdo(const co::SdoMessage& req) {
    Frame f;
    EXPECT_EQ(co::encode_sdo_request(req, f), co::Status::ok);
    send(f);
    for (const Frame& r : collect()) {
      co::SdoMessage m;
      if (r.id == co::cob_sdo_tx(id) && co::decode_sdo_response(r, m) == co::Status::ok) {
        return m;
      }
    }
    return std::nullopt;
  }

  // One bus cycle: SYNC, read TPDO1, send the RPDO; returns TPDO1 if it came.
  std::optional<Feedback> cycle(std::uint16_t controlword, std::int32_t target) {
    Frame f;
    EXPECT_EQ(co::encode_sync(0, f), co::Status::ok);
    send(f);
    std::optional<Feedback> fb;
    for (const Frame& r : collect()) {
      co::PdoValues v{};
      if (r.id == co::cob_tpdo(1, id) &&
          co::decode_pdo(r, r.id, tpdo1_map(), v) == co::Status::ok) {
        fb = Feedback{static_cast<std::uint16_t>(v[0]),
                      static_cast<std::int32_t>(co::sign_extend(v[1], 32))};
      }
    }
    co::PdoValues out{};
    out[0] = controlword;
    out[1] = static_cast<std::uint32_t>(target);
    EXPECT_EQ(co::encode_pdo(co::cob_rpdo(1, id), rpdo_map(), out, false, f), co::Status::ok);
    send(f);
    now += kCycle;
    return fb;
  }

  // Runs the master-side CiA 402 state machine until the target is reached or `cycles` pass.
  cia402::Progress drive_to(cia402::Target target, int cycles, std::int32_t hold_target) {
    cia402::DriveStateMachine sm(200ms);
    sm.request(target, now);
    std::uint16_t cw = 0;
    cia402::Progress p = cia402::Progress::in_progress;
    for (int i = 0; i < cycles; ++i) {
      const auto fb = cycle(cw, hold_target);
      if (!fb) {
        continue;
      }
      const auto step = sm.update(fb->statusword, now);
      cw = step.controlword;
      p = step.progress;
      if (p == cia402::Progress::reached || p == cia402::Progress::timed_out) {
        break;
      }
    }
    stuck = sm.stuck_state();
    return p;
  }
  cia402::State stuck = cia402::State::unknown;

  int count(std::uint32_t cob) const {
    return static_cast<int>(
        std::count_if(all.begin(), all.end(), [cob](const Frame& f) { return f.id == cob; }));
  }
};

}  // namespace

TEST(DriveEmulator, BootUpThenHeartbeatInPreOperational) {
  Harness h(shipped(3));
  auto frames = h.advance(0ms);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].id, 0x703u);
  EXPECT_EQ(frames[0].len, 1);
  EXPECT_EQ(frames[0].data[0], 0x00);  // boot-up
  EXPECT_TRUE(h.advance(99ms).empty());
  frames = h.advance(1ms);
  ASSERT_EQ(frames.size(), 1u);
  co::Heartbeat hb;
  ASSERT_EQ(co::decode_heartbeat(frames[0], hb), co::Status::ok);
  EXPECT_EQ(hb.state, co::NmtState::pre_operational);
  EXPECT_EQ(h.drive.state(), cia402::State::switch_on_disabled);
}

TEST(DriveEmulator, MasterScriptReachesOperationEnabledAndTracksTarget) {
  DriveEmulatorConfig cfg = shipped(2);
  cfg.axis.max_velocity_counts_s = 2.0e6;
  cfg.axis.time_constant_s = 0.02;
  cfg.axis.initial_position_counts = 5000;
  Harness h(cfg);
  (void)h.advance(0ms);
  // SDO in pre-operational: device type, CSP mode, supported modes.
  auto r = h.sdo(co::sdo_read(2, 0x1000, 0));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, co::SdoKind::upload_response);
  EXPECT_EQ(r->value, 0x00020192u);
  r = h.sdo(co::sdo_write(2, 0x6060, 0, 1, 8));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, co::SdoKind::download_response);
  r = h.sdo(co::sdo_read(2, 0x6061, 0));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->value, 8u);
  // No PDOs before NMT start.
  EXPECT_FALSE(h.cycle(0, 0));
  h.nmt(co::NmtCommand::start);
  EXPECT_EQ(h.drive.nmt_state(), co::NmtState::operational);
  auto fb = h.cycle(0, 5000);
  ASSERT_TRUE(fb);
  EXPECT_EQ(cia402::decode_statusword(fb->statusword), cia402::State::switch_on_disabled);
  EXPECT_EQ(fb->position, 5000);

  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 20, 5000), cia402::Progress::reached);
  EXPECT_EQ(h.drive.state(), cia402::State::operation_enabled);
  EXPECT_EQ(h.drive.position_counts(), 5000);  // no jump on enable

  // Command a step of 100000 counts; the position follows under the velocity limit.
  const std::int32_t goal = 105000;
  std::int32_t last = 5000;
  const double max_step = cfg.axis.max_velocity_counts_s * 0.004 + 1.0;
  bool reached = false;
  for (int i = 0; i < 200; ++i) {
    fb = h.cycle(cia402::cw::kEnableOperation, goal);
    ASSERT_TRUE(fb);
    EXPECT_LE(fb->position - last, max_step);
    EXPECT_GE(fb->position, last);  // monotone, no overshoot
    last = fb->position;
    if ((fb->statusword & cia402::sw::kTargetReached) != 0 && fb->position > goal - 200) {
      reached = true;
      break;
    }
  }
  EXPECT_TRUE(reached);
  EXPECT_NEAR(last, goal, cfg.axis.target_window_counts);
  // The velocity limit made it take at least distance / vmax.
  EXPECT_GE(h.drive.counters().syncs, static_cast<std::uint64_t>(100000 / max_step));
}

TEST(DriveEmulator, SdoAbortsOverTheBus) {
  Harness h(shipped(1));
  (void)h.advance(0ms);
  auto abort_code = [&h](const co::SdoMessage& req) -> std::uint32_t {
    const auto r = h.sdo(req);
    if (!r || r->kind != co::SdoKind::abort) {
      return 0;
    }
    return r->value;
  };
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x6041, 0, 2, 0x0F)), 0x06010002u);
  EXPECT_EQ(abort_code(co::sdo_read(1, 0x2FFF, 0)), 0x06020000u);  // 0x2000.. are vendor objects
  EXPECT_EQ(abort_code(co::sdo_read(1, 0x6041, 7)), 0x06090011u);
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x6040, 0, 4, 0x06)), 0x06070010u);
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x6060, 0, 1, 1)), 0x06090030u);  // PP not supported
  // A mapping that cannot be mapped, and remapping while enabled.
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x1A00, 1, 4, 0x60410010)), 0x06010000u);
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x1A00, 0, 1, 0)), 0u);
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x1A00, 1, 4, 0x10170010)), 0u);
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x1A00, 0, 1, 1)), 0x06040041u);
  h.nmt(co::NmtCommand::start);
  EXPECT_EQ(abort_code(co::sdo_write(1, 0x1A00, 0, 1, 0)), 0x08000022u);
  // A block download initiate (ccs 6) is answered with "command specifier not valid" (segmented
  // transfers are served since issue 18: sdo_test.cpp).
  Frame seg;
  seg.id = 0x601;
  seg.len = 8;
  seg.data = {0xC2, 0x00, 0x20, 0x00, 10, 0, 0, 0};
  h.send(seg);
  const auto frames = h.collect();
  ASSERT_EQ(frames.size(), 1u);
  co::SdoMessage m;
  ASSERT_EQ(co::decode_sdo_response(frames[0], m), co::Status::ok);
  EXPECT_EQ(m.kind, co::SdoKind::abort);
  EXPECT_EQ(m.value, 0x05040001u);
}

TEST(DriveEmulator, RemapTpdoBySdoInPreOperational) {
  Harness h(shipped(1));
  (void)h.advance(0ms);
  ASSERT_EQ(h.sdo(co::sdo_write(1, 0x1A00, 0, 1, 0))->kind, co::SdoKind::download_response);
  ASSERT_EQ(h.sdo(co::sdo_write(1, 0x1A00, 1, 4, 0x60640020))->kind,
            co::SdoKind::download_response);
  ASSERT_EQ(h.sdo(co::sdo_write(1, 0x1A00, 0, 1, 1))->kind, co::SdoKind::download_response);
  h.nmt(co::NmtCommand::start);
  Frame sync;
  (void)co::encode_sync(0, sync);
  h.send(sync);
  const auto frames = h.collect();
  const auto it =
      std::find_if(frames.begin(), frames.end(), [](const Frame& f) { return f.id == 0x181; });
  ASSERT_NE(it, frames.end());
  EXPECT_EQ(it->len, 4);  // position actual only
}

TEST(DriveEmulator, FaultAtTimeSendsEmcyAndFaultBitThenResets) {
  DriveEmulatorConfig cfg = shipped(4);
  cfg.faults.fault_at = 200ms;
  Harness h(cfg);
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 20, 0), cia402::Progress::reached);
  while (h.now < 200ms) {
    (void)h.cycle(cia402::cw::kEnableOperation, 0);
  }
  auto fb = h.cycle(cia402::cw::kEnableOperation, 0);
  fb = h.cycle(cia402::cw::kEnableOperation, 0);
  ASSERT_TRUE(fb);
  EXPECT_NE(fb->statusword & cia402::sw::kFault, 0);
  EXPECT_EQ(cia402::decode_statusword(fb->statusword), cia402::State::fault);
  // The EMCY: 0x84, code 0x2310, error register generic + current.
  const auto emcy =
      std::find_if(h.all.begin(), h.all.end(), [](const Frame& f) { return f.id == 0x084; });
  ASSERT_NE(emcy, h.all.end());
  co::Emcy e;
  ASSERT_EQ(co::decode_emcy(*emcy, e), co::Status::ok);
  EXPECT_EQ(e.error_code, 0x2310);
  EXPECT_EQ(e.error_register, 0x03);
  EXPECT_EQ(h.sdo(co::sdo_read(4, 0x603F, 0))->value, 0x2310u);
  // Enabling alone does not clear it; a fault reset edge does, with an "error reset" EMCY.
  EXPECT_EQ(h.drive_to(cia402::Target::enabled, 5, 0), cia402::Progress::fault);
  ASSERT_EQ(h.drive_to(cia402::Target::fault_reset, 10, 0), cia402::Progress::reached);
  EXPECT_EQ(h.count(0x084), 2);
  const auto last_emcy =
      std::find_if(h.all.rbegin(), h.all.rend(), [](const Frame& f) { return f.id == 0x084; });
  ASSERT_NE(last_emcy, h.all.rend());
  co::Emcy reset;
  ASSERT_EQ(co::decode_emcy(*last_emcy, reset), co::Status::ok);
  EXPECT_EQ(reset.error_code, 0x0000);
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 20, h.drive.position_counts()),
            cia402::Progress::reached);
}

TEST(DriveEmulator, SilencedHeartbeatStopsButPdosContinue) {
  DriveEmulatorConfig cfg = shipped(5);
  cfg.faults.silence_at = 300ms;
  Harness h(cfg);
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  int tpdos_after = 0;
  std::size_t heartbeats_before = 0;
  while (h.now < 1s) {
    const bool before = h.now < 300ms;
    const std::size_t hb0 = static_cast<std::size_t>(h.count(0x705));
    if (h.cycle(0, 0) && !before) {
      ++tpdos_after;
    }
    if (before) {
      heartbeats_before += static_cast<std::size_t>(h.count(0x705)) - hb0;
    }
  }
  // Heartbeats at 0 (boot-up), 100, 200 ms; none from 300 ms on.
  EXPECT_EQ(h.count(0x705), 3);
  EXPECT_EQ(heartbeats_before, 2u);
  EXPECT_GT(tpdos_after, 150);
}

TEST(DriveEmulator, DropIsSeededAndRoughlyTheFraction) {
  auto run = [](std::uint64_t seed) {
    DriveEmulatorConfig cfg = shipped(1);
    cfg.faults.drop_probability = 0.3;
    cfg.faults.seed = seed;
    Harness h(cfg);
    (void)h.advance(0ms);
    h.nmt(co::NmtCommand::start);
    std::vector<bool> got;
    for (int i = 0; i < 1000; ++i) {
      got.push_back(h.cycle(0, 0).has_value());
    }
    return std::make_pair(got, h.drive.counters().dropped);
  };
  const auto a = run(42);
  const auto b = run(42);
  const auto c = run(43);
  EXPECT_EQ(a.first, b.first);  // same seed, same losses
  EXPECT_NE(a.first, c.first);
  const auto received = std::count(a.first.begin(), a.first.end(), true);
  EXPECT_NEAR(static_cast<double>(received) / 1000.0, 0.7, 0.05);
  EXPECT_GT(a.second, 500u);  // TPDO1 + TPDO2 + heartbeats, 30 % of them
}

TEST(DriveEmulator, DelayHoldsTpdosAndSdoResponsesForNCycles) {
  DriveEmulatorConfig cfg = shipped(1);
  cfg.faults.delay_cycles = 3;
  Harness h(cfg);
  (void)h.advance(0ms);
  Frame req;
  ASSERT_EQ(co::encode_sdo_request(co::sdo_read(1, 0x1000, 0), req), co::Status::ok);
  h.send(req);
  EXPECT_EQ(h.count(0x581), 0);
  (void)h.collect();
  EXPECT_EQ(h.count(0x581), 0);
  h.nmt(co::NmtCommand::start);
  std::vector<int> tpdo_cycles;
  for (int i = 1; i <= 6; ++i) {
    if (h.cycle(0, 0)) {
      tpdo_cycles.push_back(i);
    }
    if (i == 3) {
      EXPECT_EQ(h.count(0x581), 1);  // released with the third SYNC
    }
    if (i < 3) {
      EXPECT_EQ(h.count(0x581), 0);
    }
  }
  // The TPDO of SYNC 1 goes out at SYNC 4.
  EXPECT_EQ(tpdo_cycles, (std::vector<int>{4, 5, 6}));
}

TEST(DriveEmulator, CorruptedFramesAreRejectedOrDifferent) {
  DriveEmulatorConfig clean = shipped(1);
  DriveEmulatorConfig bad = clean;
  bad.faults.corrupt_probability = 1.0;
  Harness a(clean);
  Harness b(bad);
  for (Harness* h : {&a, &b}) {
    (void)h->advance(0ms);
    h->nmt(co::NmtCommand::start);
    for (int i = 0; i < 50; ++i) {
      (void)h->cycle(0, 0);
    }
  }
  ASSERT_EQ(a.all.size(), b.all.size());
  int differ = 0;
  int wrong_length = 0;
  for (std::size_t i = 0; i < a.all.size(); ++i) {
    differ += a.all[i] == b.all[i] ? 0 : 1;
    wrong_length += a.all[i].len != b.all[i].len ? 1 : 0;
  }
  EXPECT_EQ(differ, static_cast<int>(a.all.size()));
  EXPECT_GT(wrong_length, 0);
  EXPECT_LT(wrong_length, differ);  // both kinds: cut length and flipped bits
  EXPECT_EQ(b.drive.counters().corrupted, b.all.size());
}

TEST(DriveEmulator, RefuseEnableStaysInSwitchOnDisabled) {
  DriveEmulatorConfig cfg = shipped(6);
  cfg.faults.refuse_enable = true;
  Harness h(cfg);
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  EXPECT_EQ(h.drive_to(cia402::Target::enabled, 100, 0), cia402::Progress::timed_out);
  EXPECT_EQ(h.stuck, cia402::State::switch_on_disabled);
  EXPECT_EQ(h.drive.state(), cia402::State::switch_on_disabled);
}

TEST(DriveEmulator, RpdoOfWrongLengthSendsEmcy8210) {
  Harness h(shipped(1));
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  Frame f;
  f.id = 0x201;
  f.len = 4;
  h.send(f);
  const auto frames = h.collect();
  ASSERT_EQ(frames.size(), 1u);
  co::Emcy e;
  ASSERT_EQ(co::decode_emcy(frames[0], e), co::Status::ok);
  EXPECT_EQ(e.error_code, 0x8210);
  EXPECT_EQ(h.drive.counters().rpdo_errors, 1u);
}

TEST(DriveEmulator, NmtStopAndResetNode) {
  Harness h(shipped(1));
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  ASSERT_TRUE(h.cycle(0, 0));
  h.nmt(co::NmtCommand::stop);
  EXPECT_FALSE(h.cycle(0, 0));
  EXPECT_FALSE(h.sdo(co::sdo_read(1, 0x1000, 0)));  // no SDO in stopped
  h.nmt(co::NmtCommand::reset_node);
  const auto frames = h.collect();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].id, 0x701u);
  EXPECT_EQ(frames[0].data[0], 0x00);
  EXPECT_EQ(h.drive.nmt_state(), co::NmtState::pre_operational);
  EXPECT_TRUE(h.sdo(co::sdo_read(1, 0x1000, 0)));
}

TEST(DriveEmulator, CyclicPathDoesNotAllocate) {
  Harness h(shipped(1));
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  Frame sync;
  (void)co::encode_sync(0, sync);
  Frame rpdo;
  co::PdoValues v{};
  (void)co::encode_pdo(0x201, rpdo_map(), v, false, rpdo);
  std::array<Frame, 16> out;
  std::size_t sent = 0;
  kr210::testing::AllocGuard guard;
  for (int i = 0; i < 1000; ++i) {
    h.drive.on_frame(sync, Duration(i * 4'000'000LL));
    h.drive.on_frame(rpdo, Duration(i * 4'000'000LL + 100'000));
    sent += h.drive.poll(Duration(i * 4'000'000LL + 200'000), out);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_GE(sent, 2000u);
}

// ---- fail safe: the drive's watchdog of the master, quick stop, delays without SYNC -----------

namespace {

Frame master_heartbeat(co::NodeId master) {
  Frame f;
  EXPECT_EQ(co::encode_heartbeat(master, co::NmtState::operational, f), co::Status::ok);
  return f;
}

int emcy_count(const std::vector<Frame>& frames, co::NodeId node, std::uint16_t code) {
  return static_cast<int>(std::count_if(frames.begin(), frames.end(), [&](const Frame& f) {
    co::Emcy e;
    return f.id == co::cob_emcy(node) && co::decode_emcy(f, e) == co::Status::ok &&
           e.error_code == code;
  }));
}

// Brings a drive to Operation enabled with the master's watchdog configured as the master does.
void enable_with_watchdog(Harness& h, std::int16_t abort_option, std::int16_t quick_stop_option,
                          std::uint16_t timeout_ms) {
  (void)h.advance(0ms);
  const std::uint32_t consumer = (127u << 16) | timeout_ms;
  ASSERT_EQ(h.sdo(co::sdo_write(h.id, 0x1016, 1, 4, consumer))->kind,
            co::SdoKind::download_response);
  ASSERT_EQ(
      h.sdo(co::sdo_write(h.id, 0x6007, 0, 2, static_cast<std::uint16_t>(abort_option)))->kind,
      co::SdoKind::download_response);
  ASSERT_EQ(
      h.sdo(co::sdo_write(h.id, 0x605A, 0, 2, static_cast<std::uint16_t>(quick_stop_option)))->kind,
      co::SdoKind::download_response);
  EXPECT_EQ(h.sdo(co::sdo_read(h.id, 0x1016, 1))->value, consumer);
  h.nmt(co::NmtCommand::start);
  h.send(master_heartbeat(127));
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 20, 0), cia402::Progress::reached);
}

}  // namespace

TEST(DriveEmulator, MissedMasterHeartbeatQuickStopsThenDisables) {
  Harness h(shipped(2));
  enable_with_watchdog(h, 3, 2, 100);
  // The master's heartbeat every 40 ms keeps it enabled.
  for (int i = 0; i < 20; ++i) {
    (void)h.advance(40ms);
    h.send(master_heartbeat(127));
  }
  EXPECT_EQ(h.drive.state(), cia402::State::operation_enabled);
  EXPECT_EQ(h.drive.counters().watchdog_trips, 0u);
  // The master dies: no heartbeat, no SYNC. After 100 ms the drive stops itself.
  (void)h.advance(90ms);
  EXPECT_EQ(h.drive.state(), cia402::State::operation_enabled);
  (void)h.advance(20ms);
  EXPECT_EQ(emcy_count(h.all, 2, 0x8130), 1);
  (void)h.advance(1ms);
  EXPECT_EQ(h.drive.state(), cia402::State::switch_on_disabled);  // 0x605A = 2: ramp, then SOD
  EXPECT_EQ(h.drive.counters().watchdog_trips, 1u);
  (void)h.advance(1s);
  EXPECT_EQ(emcy_count(h.all, 2, 0x8130), 1) << "one EMCY per loss";
}

TEST(DriveEmulator, AbortConnectionOptionsDecideTheReaction) {
  struct Case {
    std::int16_t abort_option;
    std::int16_t quick_stop_option;
    cia402::State after;
  };
  for (const Case c :
       {Case{0, 2, cia402::State::operation_enabled}, Case{1, 2, cia402::State::fault},
        Case{2, 2, cia402::State::switch_on_disabled},
        Case{3, 6, cia402::State::quick_stop_active}}) {
    Harness h(shipped(3));
    enable_with_watchdog(h, c.abort_option, c.quick_stop_option, 50);
    (void)h.advance(60ms);
    (void)h.advance(1ms);
    (void)h.advance(1ms);
    EXPECT_EQ(h.drive.state(), c.after) << "0x6007 = " << c.abort_option;
    EXPECT_EQ(emcy_count(h.all, 3, 0x8130), 1);
  }
}

TEST(DriveEmulator, WatchdogWaitsForTheFirstMasterHeartbeat) {
  // Configured but never heard from the master: a drive nobody drives is not stopped for it, and
  // an unconfigured drive (0x1016 = 0, the power-on value) watches nobody.
  Harness h(shipped(1));
  (void)h.advance(0ms);
  ASSERT_TRUE(h.sdo(co::sdo_write(1, 0x1016, 1, 4, (127u << 16) | 50u)));
  h.nmt(co::NmtCommand::start);
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 20, 0), cia402::Progress::reached);
  (void)h.advance(500ms);
  EXPECT_EQ(h.drive.state(), cia402::State::operation_enabled);
  Harness fresh(shipped(1));
  (void)fresh.advance(0ms);
  EXPECT_EQ(fresh.sdo(co::sdo_read(1, 0x1016, 1))->value, 0u);
  EXPECT_EQ(fresh.sdo(co::sdo_read(1, 0x6007, 0))->value, 0u);
}

TEST(DriveEmulator, DelayedSdoResponsesComeWithoutSync) {
  // An SDO configuration runs before any SYNC: with --delay-cycles N the answer comes N
  // interpolation periods (0x60C2, 4 ms here) late instead of never.
  DriveEmulatorConfig cfg = shipped(1);
  cfg.faults.delay_cycles = 3;
  Harness h(cfg);
  (void)h.advance(0ms);
  Frame req;
  ASSERT_EQ(co::encode_sdo_request(co::sdo_read(1, 0x1000, 0), req), co::Status::ok);
  h.send(req);
  (void)h.advance(11ms);
  EXPECT_EQ(h.count(0x581), 0);
  (void)h.advance(1ms);
  EXPECT_EQ(h.count(0x581), 1);
}

// The master asks SDOs between SYNCs (switching on reads 0x60FD after NMT start): an SDO answer
// queued behind a TPDO that waits for a SYNC must still come after its delay.
TEST(DriveEmulator, DelayedSdoResponsesAreNotHeldBehindAWaitingTpdo) {
  DriveEmulatorConfig cfg = shipped(1);
  cfg.faults.delay_cycles = 3;
  Harness h(cfg);
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  (void)h.cycle(0, 0);  // a TPDO now waits for SYNC 4, which never comes in this test
  Frame req;
  ASSERT_EQ(co::encode_sdo_request(co::sdo_read(1, 0x1000, 0), req), co::Status::ok);
  h.send(req);
  (void)h.advance(11ms);
  EXPECT_EQ(h.count(0x581), 0);
  (void)h.advance(1ms);  // 3 interpolation periods of 4 ms
  EXPECT_EQ(h.count(0x581), 1);
  EXPECT_EQ(h.count(co::cob_tpdo(1, 1)), 0);  // the TPDO still waits for its SYNC
}

TEST(DriveEmulator, FaultAfterEnableFiresDuringMotion) {
  DriveEmulatorConfig cfg = shipped(2);
  cfg.faults.fault_after_enabled = 100ms;
  Harness h(cfg);
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  (void)h.advance(500ms);  // long before enabling: nothing
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 20, 0), cia402::Progress::reached);
  EXPECT_EQ(h.drive.state(), cia402::State::operation_enabled);
  for (int i = 0; i < 30; ++i) {
    (void)h.cycle(cia402::cw::kEnableOperation, 0);
  }
  EXPECT_EQ(h.drive.state(), cia402::State::fault);
  EXPECT_EQ(emcy_count(h.all, 2, 0x2310), 1);
}

// ---- Commissioning (emulator_commissioning.cpp) ---------------------------------------------

namespace {
Harness& operational(Harness& h) {
  (void)h.advance(0ms);
  h.nmt(co::NmtCommand::start);
  return h;
}
}  // namespace

TEST(DriveEmulator, StoInputSwitchesOnButNeverEnables) {
  DriveEmulatorConfig cfg = shipped(4);
  cfg.commissioning.sto = true;
  Harness h(cfg);
  operational(h);
  EXPECT_EQ(h.drive_to(cia402::Target::enabled, 200, 0), cia402::Progress::timed_out);
  EXPECT_EQ(h.stuck, cia402::State::switched_on);
  EXPECT_EQ(h.drive.state(), cia402::State::switched_on);
  const auto r = h.sdo(co::sdo_read(4, 0x60FD, 0));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->value & kStoInputBit, kStoInputBit);
  // Without STO the same script enables, and 0x60FD shows nothing.
  Harness free(shipped(4));
  operational(free);
  EXPECT_EQ(free.drive_to(cia402::Target::enabled, 200, 0), cia402::Progress::reached);
  EXPECT_EQ(free.sdo(co::sdo_read(4, 0x60FD, 0))->value & kStoInputBit, 0u);
}

TEST(DriveEmulator, HomingOnTheCurrentPositionSetsTheHomeOffset) {
  DriveEmulatorConfig cfg = shipped(2);
  cfg.axis.initial_position_counts = 500000;
  Harness h(cfg);
  operational(h);
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 200, 500000), cia402::Progress::reached);
  // An unknown method is refused; 37 with offset 1000 is taken.
  EXPECT_EQ(h.sdo(co::sdo_write(2, 0x6098, 0, 1, 36))->kind, co::SdoKind::abort);
  EXPECT_EQ(h.sdo(co::sdo_write(2, 0x6098, 0, 1, 37))->kind, co::SdoKind::download_response);
  EXPECT_EQ(h.sdo(co::sdo_write(2, 0x607C, 0, 4, 1000))->kind, co::SdoKind::download_response);
  EXPECT_EQ(h.sdo(co::sdo_write(2, 0x6060, 0, 1, 6))->kind, co::SdoKind::download_response);
  std::optional<Feedback> fb;
  for (int i = 0; i < 3; ++i) {
    fb = h.cycle(cia402::cw::kEnableOperation, 0);
  }
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->statusword & (1u << 12), 0u);  // not attained before the start
  for (int i = 0; i < 5; ++i) {
    fb = h.cycle(cia402::cw::kEnableOperation | 0x10, 0);  // bit 4: homing operation start
  }
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->statusword & 0x3400u, 0x1400u);  // bits 10 and 12, not 13
  EXPECT_EQ(fb->position, 1000);
}

TEST(DriveEmulator, HomingOnALimitSwitchMovesAtTheSearchSpeed) {
  Harness h(shipped(1));
  operational(h);
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 200, 0), cia402::Progress::reached);
  ASSERT_EQ(h.sdo(co::sdo_write(1, 0x6098, 0, 1, 17))->kind, co::SdoKind::download_response);
  ASSERT_EQ(h.sdo(co::sdo_write(1, 0x6099, 1, 4, 1'000'000))->kind, co::SdoKind::download_response);
  ASSERT_EQ(h.sdo(co::sdo_write(1, 0x6060, 0, 1, 6))->kind, co::SdoKind::download_response);
  std::optional<Feedback> fb;
  int cycles = 0;
  bool moved_negative = false;
  for (; cycles < 200; ++cycles) {
    fb = h.cycle(cia402::cw::kEnableOperation | 0x10, 0);
    moved_negative = moved_negative || (fb && fb->position < -1000);
    if (fb && (fb->statusword & (1u << 12)) != 0) {
      break;
    }
  }
  EXPECT_TRUE(moved_negative);
  // 200000 counts at 1e6 counts/s is 0.2 s = 50 cycles of 4 ms (give or take the SYNC phase).
  EXPECT_GE(cycles, 45);
  EXPECT_LE(cycles, 60);
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->position, 0);  // home offset 0
  // Search speed 0: a homing error (bit 13), never attained.
  Harness stuck(shipped(1));
  operational(stuck);
  ASSERT_EQ(stuck.drive_to(cia402::Target::enabled, 200, 0), cia402::Progress::reached);
  (void)stuck.sdo(co::sdo_write(1, 0x6098, 0, 1, 18));
  (void)stuck.sdo(co::sdo_write(1, 0x6060, 0, 1, 6));
  for (int i = 0; i < 10; ++i) {
    fb = stuck.cycle(cia402::cw::kEnableOperation | 0x10, 0);
  }
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->statusword & 0x3000u, 0x2000u);
}

TEST(DriveEmulator, SoftwareLimitsBoundTheTargetAndFollowingErrorFaults) {
  DriveEmulatorConfig cfg = shipped(3);
  cfg.axis.max_velocity_counts_s = 1.0e5;  // slow: the target runs away from the position
  Harness h(cfg);
  operational(h);
  ASSERT_EQ(h.sdo(co::sdo_write(3, 0x607D, 1, 4, static_cast<std::uint32_t>(-20000)))->kind,
            co::SdoKind::download_response);
  ASSERT_EQ(h.sdo(co::sdo_write(3, 0x607D, 2, 4, 20000))->kind, co::SdoKind::download_response);
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 200, 0), cia402::Progress::reached);
  std::optional<Feedback> fb;
  for (int i = 0; i < 200; ++i) {
    fb = h.cycle(cia402::cw::kEnableOperation, 1'000'000);
  }
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->position, 20000);              // stopped at the limit
  EXPECT_NE(fb->statusword & (1u << 11), 0u);  // internal limit active
  // A window of 1000 counts for 20 ms: a target 50000 counts away at 1e5 counts/s is a fault.
  ASSERT_EQ(h.sdo(co::sdo_write(3, 0x6065, 0, 4, 1000))->kind, co::SdoKind::download_response);
  ASSERT_EQ(h.sdo(co::sdo_write(3, 0x6066, 0, 2, 20))->kind, co::SdoKind::download_response);
  for (int i = 0; i < 30 && h.drive.state() == cia402::State::operation_enabled; ++i) {
    (void)h.cycle(cia402::cw::kEnableOperation, -30000);
  }
  (void)h.advance(1ms);
  EXPECT_EQ(h.drive.state(), cia402::State::fault);
  EXPECT_EQ(emcy_count(h.all, 3, 0x8611), 1);
}

TEST(DriveEmulator, DriveManagedBrakeIgnoresSetpointsUntilItHasOpened) {
  DriveEmulatorConfig cfg = shipped(5);
  cfg.commissioning.drive_brake = true;
  cfg.commissioning.brake_release_ms = 100;
  Harness h(cfg);
  operational(h);
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 200, 0), cia402::Progress::reached);
  std::optional<Feedback> fb;
  for (int i = 0; i < 15; ++i) {  // 60 ms: the brake is still closed
    fb = h.cycle(cia402::cw::kEnableOperation, 50000);
  }
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->position, 0);
  for (int i = 0; i < 100; ++i) {  // open after 100 ms: the axis follows
    fb = h.cycle(cia402::cw::kEnableOperation, 50000);
  }
  EXPECT_EQ(fb->position, 50000);
}

TEST(DriveEmulator, MasterManagedBrakeOpensAndClosesWithItsDelaysAndHoldsTheAxis) {
  DriveEmulatorConfig cfg = shipped(2);
  cfg.commissioning.master_brake = true;
  cfg.commissioning.brake_release_ms = 100;
  cfg.commissioning.brake_engage_ms = 60;
  Harness h(cfg);
  operational(h);
  auto brake_object = [&h] {
    const auto m = h.sdo(co::sdo_read(2, kObjBrakeOpen, 0));
    return m && m->kind == co::SdoKind::upload_response ? static_cast<int>(m->value) : -1;
  };
  auto set_output = [&h](std::uint32_t value) {
    ASSERT_EQ(h.sdo(co::sdo_write(2, kObjDigitalOutputs, 1, 4, value))->kind,
              co::SdoKind::download_response);
  };
  ASSERT_EQ(h.drive_to(cia402::Target::enabled, 200, 0), cia402::Progress::reached);
  EXPECT_FALSE(h.drive.brake_open());  // the output is set at power-on: engaged
  EXPECT_EQ(brake_object(), 0);
  // Enabled against the closed brake: the axis stays, the setpoint is counted as against it.
  std::optional<Feedback> fb;
  for (int i = 0; i < 10; ++i) {
    fb = h.cycle(cia402::cw::kEnableOperation, 50000);
  }
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->position, 0);
  EXPECT_GE(h.drive.counters().setpoints_against_brake, 8u);
  (void)h.cycle(cia402::cw::kEnableOperation, 0);  // the master holds where the brake is
  (void)h.cycle(cia402::cw::kEnableOperation, 0);
  const auto against = h.drive.counters().setpoints_against_brake;

  // Output cleared: open release_ms later (one 4 ms cycle of resolution), not before.
  set_output(0);
  const Duration cleared = h.now;
  while (!h.drive.brake_open() && h.now - cleared < 1s) {
    (void)h.cycle(cia402::cw::kEnableOperation, 0);
  }
  EXPECT_GE(h.now - cleared, 100ms);
  EXPECT_LE(h.now - cleared, 100ms + 2 * kCycle);
  EXPECT_EQ(brake_object(), 1);
  for (int i = 0; i < 100; ++i) {
    fb = h.cycle(cia402::cw::kEnableOperation, 50000);
  }
  EXPECT_EQ(fb->position, 50000);  // open: the axis follows
  EXPECT_EQ(h.drive.counters().setpoints_against_brake, against);

  // Output set: still open for engage_ms (the drive holds), then closed and the axis stays.
  set_output(kBrakeOutputBit);
  const Duration set = h.now;
  while (h.drive.brake_open() && h.now - set < 1s) {
    (void)h.cycle(cia402::cw::kEnableOperation, 50000);
  }
  EXPECT_GE(h.now - set, 60ms);
  EXPECT_LE(h.now - set, 60ms + 2 * kCycle);
  for (int i = 0; i < 20; ++i) {
    fb = h.cycle(cia402::cw::kEnableOperation, 80000);
  }
  EXPECT_EQ(fb->position, 50000);
  EXPECT_GT(h.drive.counters().setpoints_against_brake, against);

  // Released again, then the drive disabled with the output still cleared: the brake drops by
  // itself (the output is wired through the power stage's enable), engage_ms after the disable.
  set_output(0);
  for (int i = 0; i < 40; ++i) {
    (void)h.cycle(cia402::cw::kEnableOperation, 50000);
  }
  ASSERT_TRUE(h.drive.brake_open());
  (void)h.cycle(cia402::cw::kDisableVoltage, 50000);
  (void)h.cycle(cia402::cw::kDisableVoltage, 50000);
  const Duration disabled = h.now;
  EXPECT_EQ(h.drive.state(), cia402::State::switch_on_disabled);
  while (h.drive.brake_open() && h.now - disabled < 1s) {
    (void)h.cycle(cia402::cw::kDisableVoltage, 50000);
  }
  EXPECT_FALSE(h.drive.brake_open());
  EXPECT_LE(h.now - disabled, 60ms + 2 * kCycle);
  EXPECT_EQ(h.drive.counters().brake_engagements, 2u);
  EXPECT_EQ(h.drive.counters().brake_releases, 2u);
}
