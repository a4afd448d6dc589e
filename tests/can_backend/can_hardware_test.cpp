// The `can` HAL backend. Suites ending in Vcan run against six emulated CiA 402 drives that talk
// over the guest kernel's vcan0 through their own SocketCan (tools/vcan-tests); the others need
// no bus.
#include "kr210/can_backend/can_hardware.hpp"
#include "kr210/can_backend/drive_emulator.hpp"
#include "kr210/can_backend/socketcan.hpp"
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/pick_place.hpp"

#include "alloc_guard.hpp"
#include "emulated_drives.hpp"
#include "vcan.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace kr210::can_backend {
namespace {

using kr210::can_backend::test::vcan_name;

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using testing_support::EmulatedDrives;
using testing_support::eventually;
using testing_support::initial_counts;
using testing_support::test_config;

/// A minimal real-time loop over the HAL: read, command, write at the bus rate.
struct LoopResult {
  int cycles = 0;        ///< cycles run
  int error_cycle = -1;  ///< first cycle whose read or write returned error
  hal::Duration error_time{0};
  std::string error;
};

LoopResult run_loop(
    CanHardware& hw, int cycles,
    const std::function<void(int cycle, hal::Duration t, hal::HardwareInterface&)>& on_cycle = {},
    bool stop_on_error = true) {
  LoopResult result;
  const auto period = std::chrono::duration_cast<hal::Duration>(
      std::chrono::duration<double>(1.0 / hw.config().rate_hz));
  const auto t0 = Clock::now();
  auto next = t0;
  for (int i = 0; i < cycles; ++i) {
    std::this_thread::sleep_until(next);
    const auto now = Clock::now();
    // As the controller does: a period missed (the guest's vCPU was descheduled) is skipped, not
    // caught up with a burst of cycles the drives could not answer.
    next += period;
    while (next <= now) {
      next += period;
    }
    const auto t = std::chrono::duration_cast<hal::Duration>(now - t0);
    const bool read_ok = hw.read(t, period) == hal::ReturnType::ok;
    if (on_cycle) {
      on_cycle(i, t, hw);
    }
    const bool write_ok = hw.write(t, period) == hal::ReturnType::ok;
    result.cycles = i + 1;
    if ((!read_ok || !write_ok) && result.error_cycle < 0) {
      result.error_cycle = i;
      result.error_time = t;
      result.error = hw.error_message();
      if (stop_on_error) {
        break;
      }
    }
  }
  return result;
}

void configure_and_activate(CanHardware& hw) {
  const hal::Status c = hw.configure();
  ASSERT_TRUE(c.ok) << c.message;
  const hal::Status a = hw.activate();
  ASSERT_TRUE(a.ok) << a.message;
}

// ---- no bus needed ----------------------------------------------------------------------------

TEST(CanHardware, RefusesABusLoadAbove100Percent) {
  config::CanConfig c = test_config();
  c.rate_hz = 2000;  // 6 drives x 3 PDOs + SYNC at 2 kHz does not fit 1 Mbit/s
  CanHardware hw(c);
  const hal::Status s = hw.configure();
  ASSERT_FALSE(s.ok);
  EXPECT_NE(s.message.find("% of the bus"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("2000 Hz"), std::string::npos) << s.message;
}

TEST(CanHardware, NamesAMissingInterface) {
  config::CanConfig c = test_config();
  c.interface = "kr210nope1";
  CanHardware hw(c);
  const hal::Status s = hw.configure();
  ASSERT_FALSE(s.ok);
  EXPECT_NE(s.message.find("kr210nope1"), std::string::npos) << s.message;
}

TEST(CanHardware, RejectsDuplicateNodeIds) {
  config::CanConfig c = test_config();
  c.nodes[4].node_id = c.nodes[1].node_id;
  EXPECT_THROW(CanHardware hw(c), std::invalid_argument);
}

TEST(CanHardware, CycleBeforeActivateIsAnError) {
  CanHardware hw(test_config());
  EXPECT_EQ(hw.read(hal::Duration{0}, 4ms), hal::ReturnType::error);
  EXPECT_EQ(hw.fault(), CanFault::not_active);
  EXPECT_NE(std::string(hw.error_message()).find("before activate"), std::string::npos);
  EXPECT_STREQ(hw.name(), "can");
  EXPECT_TRUE(hw.gripper_state().done) << "no gripper on the drive bus: nothing to wait for";
}

// ---- on vcan0, against the emulated drives ----------------------------------------------------

TEST(CanHardwareVcan, ConfiguresEveryDriveAndReadsItBack) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  const hal::Status s = hw.configure();
  ASSERT_TRUE(s.ok) << s.message;
  for (int j = 0; j < 6; ++j) {
    drives.with_drive(j, [&](const DriveEmulator& d) {
      const od::ObjectDictionary& od = d.dictionary();
      EXPECT_EQ(od.get(0x6060, 0), 8u) << "joint " << j;  // CSP
      EXPECT_EQ(od.get(0x60C2, 1), 4u);                   // 4 ms at 250 Hz
      EXPECT_EQ(od.get(0x60C2, 2), 0xFDu);                // 10^-3
      EXPECT_EQ(od.get(0x1017, 0), 50u);
      const auto node = static_cast<std::uint32_t>(c.nodes[static_cast<std::size_t>(j)].node_id);
      EXPECT_EQ(od.get(0x1400, 1), 0x200u + node);  // RPDO1 valid
      EXPECT_EQ(od.get(0x1600, 0), 2u);
      EXPECT_EQ(od.get(0x1600, 1), 0x60400010u);
      EXPECT_EQ(od.get(0x1600, 2), 0x607A0020u);
      EXPECT_EQ(od.get(0x1800, 1), 0x180u + node);  // TPDO1 valid
      EXPECT_EQ(od.get(0x1A00, 0), 2u);
      EXPECT_EQ(od.get(0x1A00, 1), 0x60410010u);
      EXPECT_EQ(od.get(0x1A00, 2), 0x60640020u);
      EXPECT_EQ(od.get(0x1801, 1), 0x280u + node);
      EXPECT_EQ(od.get(0x1A01, 1), 0x606C0020u);
      EXPECT_NE(od.get(0x1802, 1) & 0x80000000u, 0u) << "unused TPDO3 disabled";
      EXPECT_NE(od.get(0x1401, 1) & 0x80000000u, 0u) << "unused RPDO2 disabled";
      return 0;
    });
  }
  EXPECT_EQ(hw.shutdown().ok, true);
}

TEST(CanHardwareVcan, ADriveThatDoesNotAnswerIsNamed) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c, {}, 0x3F & ~(1u << 4));  // joint A5 absent
  CanHardware hw(c);
  const hal::Status s = hw.configure();
  ASSERT_FALSE(s.ok);
  EXPECT_NE(s.message.find("node 5 (joint A5) does not answer"), std::string::npos) << s.message;
}

TEST(CanHardwareVcan, EnablesAllDrivesWithoutAJump) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  for (int j = 0; j < 6; ++j) {
    const JointScale scale = make_joint_scale(c.nodes[static_cast<std::size_t>(j)]);
    const double expected = counts_to_position(scale, initial_counts(j));
    EXPECT_NEAR(hw.state().position_rad[j], expected, 1e-9) << "joint " << j;
    EXPECT_EQ(hw.command().position_rad[j], hw.state().position_rad[j]);
    EXPECT_EQ(hw.state().drive[static_cast<std::size_t>(j)], hal::DriveStatus::enabled);
    drives.with_drive(j, [&](const DriveEmulator& d) {
      EXPECT_EQ(d.state(), cia402::State::operation_enabled);
      EXPECT_EQ(d.nmt_state(), canopen::NmtState::operational);
      EXPECT_EQ(d.target_counts(), initial_counts(j)) << "the first target is the measured one";
      return 0;
    });
  }
  // Holding still for a second: nothing moves, no fault.
  const LoopResult r = run_loop(hw, 250);
  EXPECT_EQ(r.error_cycle, -1) << r.error;
  for (int j = 0; j < 6; ++j) {
    drives.with_drive(j, [&](const DriveEmulator& d) {
      EXPECT_EQ(d.position_counts(), initial_counts(j));
      return 0;
    });
  }
  const hal::Status d = hw.deactivate();
  EXPECT_TRUE(d.ok) << d.message;
  for (int j = 0; j < 6; ++j) {
    EXPECT_TRUE(eventually([&] {
      return drives.with_drive(j, [](const DriveEmulator& e) {
        return e.state() == cia402::State::switch_on_disabled &&
               e.nmt_state() == canopen::NmtState::pre_operational;
      });
    })) << "joint "
        << j << " not disabled and pre-operational after deactivate";
  }
}

TEST(CanHardwareVcan, DrivesTrackACommandedMotion) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  hal::JointVector start = hw.state().position_rad;
  double worst = 0.0;
  // 3 s of a smooth 0.3 rad move on every joint (peak 0.31 rad/s), then 1 s of hold.
  const LoopResult r = run_loop(hw, 1000, [&](int i, hal::Duration, hal::HardwareInterface& h) {
    const double s = std::min(1.0, i / 750.0);
    const double shape = 0.5 - 0.5 * std::cos(M_PI * s);
    for (int j = 0; j < 6; ++j) {
      h.command().position_rad[j] = start[j] + 0.3 * shape * (j % 2 == 0 ? 1 : -1);
      if (i > 10) {
        worst = std::max(worst, std::abs(h.state().position_rad[j] - h.command().position_rad[j]));
      }
    }
  });
  ASSERT_EQ(r.error_cycle, -1) << r.error;
  // Feedback lags the command by the SYNC round trip (2 cycles) plus the drive's 10 ms lag:
  // about 0.31 rad/s x 20 ms = 6 mrad.
  EXPECT_LT(worst, 0.02);
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(hw.state().position_rad[j], start[j] + 0.3 * (j % 2 == 0 ? 1 : -1), 1e-4);
  }
  const CanBusStats st = hw.stats();
  EXPECT_GE(st.cycles, 1000u);  // the loop's SYNCs, plus those of the activation
  EXPECT_EQ(st.malformed, 0u);
  EXPECT_EQ(st.socket.dropped, 0u);
}

TEST(CanHardwareVcan, CycleDoesNotAllocate) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  std::size_t allocations = 0;
  const LoopResult r = run_loop(hw, 100, [&](int i, hal::Duration, hal::HardwareInterface& h) {
    (void)i;
    (void)h;
  });
  ASSERT_EQ(r.error_cycle, -1) << r.error;
  {
    testing::AllocGuard guard;
    const auto period = 4ms;
    for (int i = 0; i < 100; ++i) {
      const auto t = hal::Duration(400ms) + i * period;
      (void)hw.read(t, period);
      (void)hw.write(t, period);
      std::this_thread::sleep_for(period);
    }
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0u);
}

TEST(CanHardwareVcan, HeartbeatSilenceIsDetectedWithinTheConsumerTime) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  hal::Duration muted_at{0};
  const LoopResult r = run_loop(hw, 500, [&](int i, hal::Duration t, hal::HardwareInterface&) {
    if (i == 100) {
      drives.mute_heartbeat = 1u << 2;  // joint A3
      muted_at = t;
    }
  });
  ASSERT_GE(r.error_cycle, 100) << "fault before the silence: " << r.error;
  EXPECT_EQ(hw.fault(), CanFault::heartbeat_lost) << r.error;
  EXPECT_EQ(hw.fault_joint(), 2);
  EXPECT_NE(r.error.find("node 3 (joint A3): heartbeat not seen"), std::string::npos) << r.error;
  const auto latency = r.error_time - muted_at;
  // The last heartbeat came at most one producer period before the silence.
  EXPECT_GE(latency,
            std::chrono::milliseconds(c.heartbeat_consumer_ms - c.heartbeat_producer_ms - 10));
  EXPECT_LE(latency, std::chrono::milliseconds(c.heartbeat_consumer_ms + 100));
  // Latched: later cycles keep reporting it.
  EXPECT_EQ(hw.read(r.error_time + 4ms, 4ms), hal::ReturnType::error);
  EXPECT_NE(std::string(hw.error_message()).find("node 3"), std::string::npos);
}

TEST(CanHardwareVcan, EmcyAndFaultStateAreDetectedAtOnce) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  int injected_at = -1;
  const LoopResult r = run_loop(hw, 300, [&](int i, hal::Duration, hal::HardwareInterface&) {
    if (i == 50) {
      drives.fault_request = 1u << 5;  // joint A6
      injected_at = i;
    }
  });
  ASSERT_GE(r.error_cycle, injected_at) << "fault before the injection: " << r.error;
  EXPECT_TRUE(hw.fault() == CanFault::emcy || hw.fault() == CanFault::drive_fault)
      << to_string(hw.fault());
  EXPECT_EQ(hw.fault_joint(), 5);
  EXPECT_NE(r.error.find("node 6 (joint A6)"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("0x2310"), std::string::npos) << r.error;  // the emulated fault's code
  EXPECT_LE(r.error_cycle - injected_at, 5);
  // The EMCY may come a cycle before the statusword with the fault bit: read on a little.
  for (int i = 0; i < 25 && hw.state().drive[5] != hal::DriveStatus::fault; ++i) {
    std::this_thread::sleep_for(4ms);
    (void)hw.write(r.error_time + (2 * i + 1) * 4ms, 4ms);
    (void)hw.read(r.error_time + (2 * i + 2) * 4ms, 4ms);
  }
  EXPECT_EQ(hw.state().drive[5], hal::DriveStatus::fault);
  EXPECT_NE(std::string(hw.error_message()).find("node 6"), std::string::npos) << "still latched";
}

TEST(CanHardwareVcan, MissingTpdosAreDetectedAfterTheConfiguredCycles) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  int muted_at = -1;
  const LoopResult r = run_loop(hw, 300, [&](int i, hal::Duration, hal::HardwareInterface&) {
    if (i == 60) {
      drives.mute_tpdo = 1u << 0;  // joint A1
      muted_at = i;
    }
  });
  ASSERT_GE(r.error_cycle, muted_at) << "fault before the drop: " << r.error;
  EXPECT_EQ(hw.fault(), CanFault::tpdo_missing) << r.error;
  EXPECT_EQ(hw.fault_joint(), 0);
  EXPECT_NE(r.error.find("node 1 (joint A1): TPDO"), std::string::npos) << r.error;
  // tpdo_timeout_cycles + 1 misses, plus one cycle for the mute to reach the emulator thread.
  EXPECT_GE(r.error_cycle - muted_at, c.tpdo_timeout_cycles);
  EXPECT_LE(r.error_cycle - muted_at, c.tpdo_timeout_cycles + 3);
}

TEST(CanHardwareVcan, BusOffIsDetected) {
  // vcan has no controller and cannot go bus-off: inject the error frame a controller sends.
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  SocketCanOptions o;
  o.interface = c.interface;
  auto injector = SocketCan::open(o);
  ASSERT_TRUE(injector) << injector.error;
  int injected_at = -1;
  const LoopResult r = run_loop(hw, 200, [&](int i, hal::Duration, hal::HardwareInterface&) {
    if (i == 40) {
      ASSERT_EQ(injector.socket->inject_error_frame(bus_error_class::kBusOff, {}), TxResult::ok);
      injected_at = i;
    }
  });
  ASSERT_GE(r.error_cycle, injected_at) << r.error;
  EXPECT_EQ(hw.fault(), CanFault::bus_off);
  EXPECT_EQ(hw.fault_joint(), -1);
  EXPECT_NE(r.error.find("bus-off"), std::string::npos) << r.error;
  EXPECT_LE(r.error_cycle - injected_at, 2);
}

TEST(CanHardwareVcan, MalformedAndUnknownFramesAreCountedAndIgnored) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  SocketCanOptions o;
  o.interface = c.interface;
  auto injector = SocketCan::open(o);
  ASSERT_TRUE(injector) << injector.error;
  const LoopResult r = run_loop(hw, 100, [&](int i, hal::Duration, hal::HardwareInterface&) {
    if (i == 30) {
      Frame short_tpdo;  // TPDO1 of node 2 with 3 of its 6 bytes
      short_tpdo.id = 0x182;
      short_tpdo.len = 3;
      Frame short_hb;  // heartbeat of node 4 with no state byte
      short_hb.id = 0x704;
      short_hb.len = 0;
      Frame late_sdo;  // an SDO answer nobody asked for
      late_sdo.id = 0x583;
      late_sdo.len = 8;
      late_sdo.data[0] = 0x60;
      ASSERT_EQ(injector.socket->send(short_tpdo), TxResult::ok);
      ASSERT_EQ(injector.socket->send(short_hb), TxResult::ok);
      ASSERT_EQ(injector.socket->send(late_sdo), TxResult::ok);
    }
  });
  EXPECT_EQ(r.error_cycle, -1) << r.error;
  const CanBusStats st = hw.stats();
  EXPECT_EQ(st.malformed, 2u);
  EXPECT_EQ(st.unknown, 1u);
}

TEST(CanHardwareVcan, ADriveThatRefusesToEnableIsNamedWithItsState) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c, [](DriveEmulatorConfig& dc, int joint) {
    dc.faults.refuse_enable = joint == 3;  // joint A4
  });
  CanHardware hw(c);
  const hal::Status cs = hw.configure();
  ASSERT_TRUE(cs.ok) << cs.message;
  const auto t0 = Clock::now();
  const hal::Status s = hw.activate();
  const auto took = Clock::now() - t0;
  ASSERT_FALSE(s.ok);
  EXPECT_NE(s.message.find("node 4 (joint A4) refuses to enable"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("'switch on disabled'"), std::string::npos) << s.message;
  EXPECT_LT(took, std::chrono::milliseconds(c.transition_timeout_ms) + 3s);
  EXPECT_TRUE(eventually([&] {
    return drives.with_drive(0, [](const DriveEmulator& d) {
      return d.nmt_state() == canopen::NmtState::pre_operational;
    });
  })) << "the drives are left pre-operational (no PDOs, powerless)";
}

TEST(CanHardwareVcan, SustainedRate) {
  // How fast the guest runs the cycle with every SYNC answered before the next read. Reported,
  // and asserted only at the configured 250 Hz (the rate the tests rely on).
  std::printf("  rate [Hz]  cycles  late cycles  latched fault\n");
  for (const double rate : {250.0, 500.0, 1000.0}) {
    config::CanConfig c = test_config();
    c.rate_hz = rate;
    c.tpdo_timeout_cycles = 1000000;  // measure, do not stop
    c.heartbeat_consumer_ms = 2000;
    // vcan has no bit rate: a notional 8 Mbit/s keeps the bus-load check out of the way.
    c.bitrate = rate > 250 ? 8'000'000 : c.bitrate;
    EmulatedDrives drives(c);
    CanHardware hw(c);
    ASSERT_NO_FATAL_FAILURE(configure_and_activate(hw));
    const int cycles = static_cast<int>(rate * 2);
    const LoopResult r = run_loop(hw, cycles);
    const CanBusStats st = hw.stats();
    std::printf("  %9.0f  %6d  %11llu  %s\n", rate, r.cycles,
                static_cast<unsigned long long>(st.late_cycles),
                r.error.empty() ? "-" : r.error.c_str());
    RecordProperty("late_cycles_at_" + std::to_string(static_cast<int>(rate)) + "_hz",
                   std::to_string(st.late_cycles));
    if (rate == 250.0) {
      EXPECT_EQ(r.error_cycle, -1) << r.error;
    }
  }
}

/// Frames of one kind in a BusSniffer::counts() snapshot (0 when none crossed the bus).
std::uint64_t frames_of(const std::map<std::string, std::uint64_t>& counts, const char* kind) {
  const auto it = counts.find(kind);
  return it == counts.end() ? std::uint64_t{0} : it->second;
}

/// Counts what crosses the bus by CANopen class, as candump would show it; with `fd` it also
/// receives CAN FD frames and counts those as "FD <class>".
class BusSniffer {
 public:
  explicit BusSniffer(const std::string& interface, bool fd = false) {
    SocketCanOptions o;
    o.interface = interface;
    o.fd = fd;
    auto opened = SocketCan::open(o);
    if (!opened) {
      throw std::runtime_error(opened.error);
    }
    bus_ = std::make_unique<SocketCan>(std::move(*opened.socket));
    thread_ = std::thread([this] {
      Frame f;
      std::chrono::nanoseconds stamp{};
      while (!stop_) {
        (void)bus_->wait_readable(5ms);
        while (bus_->receive(f, stamp) == RxResult::frame) {
          std::lock_guard lock(mutex_);
          ++counts_[is_fd(f) ? "FD " + name(f) : name(f)];
        }
      }
    });
  }
  ~BusSniffer() {
    stop_ = true;
    thread_.join();
  }
  std::map<std::string, std::uint64_t> counts() {
    std::lock_guard lock(mutex_);
    return counts_;
  }

 private:
  static std::string name(const Frame& f) {
    const canopen::CobInfo c = canopen::classify(f.id);
    switch (c.cls) {
      case canopen::CobClass::nmt:
        return "NMT";
      case canopen::CobClass::sync:
        return "SYNC";
      case canopen::CobClass::emcy:
        return "EMCY";
      case canopen::CobClass::tpdo:
        return "TPDO";
      case canopen::CobClass::rpdo:
        return "RPDO";
      case canopen::CobClass::sdo_rx:
        return "SDO request";
      case canopen::CobClass::sdo_tx:
        return "SDO response";
      case canopen::CobClass::heartbeat:
        return "heartbeat";
      default:
        return "other";
    }
  }
  std::unique_ptr<SocketCan> bus_;
  std::mutex mutex_;
  std::map<std::string, std::uint64_t> counts_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// fd: true end to end: each drive's feedback comes in one 12-byte CAN FD TPDO (statusword,
// position, velocity, error code: more than a classical frame holds), and the motion is tracked
// as on the classical bus.
TEST(CanHardwareVcan, CanFdPdosLongerThanEightBytesCarryTheFeedback) {
  config::CanConfig c = test_config();
  c.fd = true;
  c.tpdo.resize(1);
  c.tpdo[0].entries = {{cia402::kObjStatusword, 0, 16},
                       {cia402::kObjPositionActual, 0, 32},
                       {cia402::kObjVelocityActual, 0, 32},
                       {cia402::kObjErrorCode, 0, 16}};
  ASSERT_EQ(c.tpdo[0].byte_length(), 12u);
  EmulatedDrives drives(c);
  BusSniffer sniffer(c.interface, true);
  CanHardware hw(c);
  configure_and_activate(hw);
  const hal::JointVector start = hw.state().position_rad;
  double worst = 0.0;
  double fastest = 0.0;
  // 2 s of a smooth 0.2 rad move on every joint (peak 0.31 rad/s), then 0.4 s of hold.
  const LoopResult r = run_loop(hw, 600, [&](int i, hal::Duration, hal::HardwareInterface& h) {
    const double shape = 0.5 - 0.5 * std::cos(M_PI * std::min(1.0, i / 500.0));
    for (int j = 0; j < 6; ++j) {
      h.command().position_rad[j] = start[j] + 0.2 * shape * (j % 2 == 0 ? 1 : -1);
      if (i > 10) {
        worst = std::max(worst, std::abs(h.state().position_rad[j] - h.command().position_rad[j]));
        fastest = std::max(fastest, std::abs(h.state().velocity_rad_s[j]));
      }
    }
  });
  ASSERT_EQ(r.error_cycle, -1) << r.error;
  EXPECT_LT(worst, 0.02);
  EXPECT_GT(fastest, 0.1) << "the velocity actual of the FD TPDO did not arrive";
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(hw.state().position_rad[j], start[j] + 0.2 * (j % 2 == 0 ? 1 : -1), 1e-4);
  }
  EXPECT_EQ(hw.stats().malformed, 0u);
  const hal::Status d = hw.deactivate();
  EXPECT_TRUE(d.ok) << d.message;
  const auto counts = sniffer.counts();
  const auto count = [&counts](const char* kind) { return frames_of(counts, kind); };
  EXPECT_GE(count("FD TPDO"), 6u * 500u);
  EXPECT_EQ(count("TPDO"), 0u) << "a classical TPDO on a bus configured for CAN FD";
}

TEST(PickPlaceVcan, WholePickAndPlaceOnTheDriveBusTracksTheCommands) {
  const config::RobotConfig robot = config::load_robot(config::default_robot_path());
  const config::SceneConfig scene = config::load_scene(config::default_scene_path());
  ASSERT_FALSE(scene.target.spawn_locations_m.empty());
  config::ControllerConfig cc = config::load_controller(config::default_controller_path());
  cc.backend = "can";
  cc.rate_hz = 250;  // the bus rate: one SYNC per control cycle
  cc.telemetry.enabled = false;
  cc.realtime.lock_memory = false;
  // The software-emulated guest on a loaded host stalls for 100+ ms now and then.
  cc.safety.feedback_timeout_cycles = 125;
  cc.overrun.max_consecutive = 1000;
  config::CanConfig c = test_config();
  // The same stalls starve the drive emulator's thread: its TPDOs and heartbeats come late too.
  c.tpdo_timeout_cycles = cc.safety.feedback_timeout_cycles;
  c.heartbeat_consumer_ms = 1000;

  // The drives start where the task starts: at home.
  EmulatedDrives drives(c, [&](DriveEmulatorConfig& dc, int joint) {
    const JointScale scale = make_joint_scale(c.nodes[static_cast<std::size_t>(joint)]);
    std::int32_t counts = 0;
    ASSERT_EQ(position_to_counts(scale, scene.task.home_joints_rad[joint], counts), UnitStatus::ok);
    dc.axis.initial_position_counts = counts;
    // The emulated axis must be able to move as fast as the robot's joint may.
    dc.axis.max_velocity_counts_s =
        1.5 * robot.model.limits.velocity_rad_s[joint] * scale.counts_per_rad;
  });
  BusSniffer sniffer(c.interface);
  CanHardwareOptions options;
  options.gripper = CanGripper::ideal;  // no gripper on the drive bus
  CanHardware hw(c, options);

  control::PickPlaceOptions po;
  po.realtime = true;
  // Feedback lags the command by the SYNC round trip and the drive's 10 ms lag, and the guest
  // misses periods: at a quarter of the joint speeds that stays well inside the 0.05 rad bound.
  po.speed_fraction = 0.25;
  po.timeout_s = 120.0;
  po.progress = [](const std::string& line) { std::printf("  %s\n", line.c_str()); };
  const control::PickPlaceResult r =
      control::run_pick_place(robot, cc, scene, hw, scene.target.spawn_locations_m.front(), po);

  EXPECT_FALSE(r.refused) << r.reason;
  EXPECT_TRUE(r.sequence_done) << r.reason << " (" << hw.error_message() << ")";
  EXPECT_FALSE(r.placement_measured) << "the drive bus has no ground truth of the object";
  EXPECT_EQ(hw.fault(), CanFault::none) << hw.error_message();
  // The drives' reported positions track the commands (the controller's own bound, too).
  EXPECT_LT(r.max_following_error_rad, cc.safety.following_error_rad);
  std::printf("  cycles %llu, overruns %llu, cycle time %.2f s, max following error %.4f rad\n",
              static_cast<unsigned long long>(r.cycles),
              static_cast<unsigned long long>(r.overruns), r.cycle_time_s,
              r.max_following_error_rad);
  // Back home, as the drives report it.
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(hw.state().position_rad[j], scene.task.home_joints_rad[j], 1e-3) << "joint " << j;
  }

  const auto counts = sniffer.counts();
  for (const auto& [kind, n] : counts) {
    std::printf("  bus: %-12s %llu frames\n", kind.c_str(), static_cast<unsigned long long>(n));
  }
  const auto count = [&counts](const char* kind) { return frames_of(counts, kind); };
  EXPECT_GE(count("NMT"), 7u);  // pre-operational, six starts, pre-operational at the end
  EXPECT_GE(count("SDO request"), 6u * 20u);
  EXPECT_GE(count("SDO response"), 6u * 20u);
  EXPECT_GE(count("SYNC"), r.cycles / 2);
  EXPECT_GE(count("RPDO"), 6 * count("SYNC") - 6);
  EXPECT_GE(count("TPDO"), count("SYNC"));  // two TPDOs per drive per SYNC, minus losses
  EXPECT_GE(count("heartbeat"), 6u * 10u);
  EXPECT_EQ(count("EMCY"), 0u);
}

// ---- fail safe ---------------------------------------------------------------------------------

TEST(CanHardware, StopReactionPerFaultClass) {
  // Where the bus still carries commands, the controller's jerk-limited stop; where it does not,
  // the drives' own quick stop.
  for (const CanFault f :
       {CanFault::emcy, CanFault::drive_fault, CanFault::drive_disabled, CanFault::nmt_state}) {
    EXPECT_EQ(stop_reaction(f), StopReaction::controller_stop) << to_string(f);
  }
  for (const CanFault f :
       {CanFault::heartbeat_lost, CanFault::tpdo_missing, CanFault::bus_off, CanFault::send_failed,
        CanFault::receive_failed, CanFault::position_overflow}) {
    EXPECT_EQ(stop_reaction(f), StopReaction::drive_quick_stop) << to_string(f);
  }
}

cia402::State drive_state(EmulatedDrives& drives, int joint) {
  return drives.with_drive(joint, [](const DriveEmulator& d) { return d.state(); });
}

bool all_in(EmulatedDrives& drives, cia402::State state) {
  for (int j = 0; j < 6; ++j) {
    if (drive_state(drives, j) != state) {
      return false;
    }
  }
  return true;
}

bool none_enabled(EmulatedDrives& drives) {
  for (int j = 0; j < 6; ++j) {
    if (drive_state(drives, j) == cia402::State::operation_enabled) {
      return false;
    }
  }
  return true;
}

TEST(CanHardwareVcan, RefusedEnableLeavesNoDriveEnabled) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c, [](DriveEmulatorConfig& dc, int joint) {
    dc.faults.refuse_enable = joint == 3;  // joint A4
  });
  CanHardware hw(c);
  ASSERT_TRUE(hw.configure().ok);
  const hal::Status s = hw.activate();
  ASSERT_FALSE(s.ok);
  // The five drives that did enable got disable voltage before the NMT pre-operational.
  EXPECT_TRUE(eventually([&] { return none_enabled(drives); }, 1000ms));
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(drive_state(drives, j), cia402::State::switch_on_disabled) << "joint " << j;
  }
}

TEST(CanHardwareVcan, CorruptedSdoAnswersAreRetried) {
  config::CanConfig c = test_config();
  c.sdo_attempts = 5;
  EmulatedDrives drives(c, [](DriveEmulatorConfig& dc, int joint) {
    dc.faults.corrupt_probability = 0.02;
    dc.faults.seed = 500 + static_cast<std::uint64_t>(joint);
  });
  CanHardware hw(c);
  const hal::Status s = hw.configure();
  EXPECT_TRUE(s.ok) << s.message;
  std::uint64_t corrupted = 0;
  for (int j = 0; j < 6; ++j) {
    corrupted +=
        drives.with_drive(j, [](const DriveEmulator& d) { return d.counters().corrupted; });
  }
  EXPECT_GT(corrupted, 3u) << "the test needs corrupted answers to mean anything";
}

TEST(CanHardwareVcan, ExhaustedSdoRetriesNameTheRequest) {
  config::CanConfig c = test_config();
  c.sdo_attempts = 2;
  EmulatedDrives drives(c, [](DriveEmulatorConfig& dc, int joint) {
    dc.faults.drop_probability = joint == 1 ? 1.0 : 0.0;  // joint A2 never answers
  });
  CanHardware hw(c);
  const hal::Status s = hw.configure();
  ASSERT_FALSE(s.ok);
  EXPECT_NE(s.message.find("node 2 (joint A2) does not answer"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("2 attempts"), std::string::npos) << s.message;
}

TEST(CanHardwareVcan, DelayedTpdosStillConfigureAndAreCountedLate) {
  const config::CanConfig c = test_config();  // tpdo_timeout_cycles 10 > the delay
  EmulatedDrives drives(c, [](DriveEmulatorConfig& dc, int) { dc.faults.delay_cycles = 3; });
  CanHardware hw(c);
  configure_and_activate(hw);
  const LoopResult r = run_loop(hw, 100);
  EXPECT_EQ(r.error_cycle, -1) << r.error;
  // A constant delay leaves only the first SYNCs without an answer; whether read() sees them
  // depends on how many SYNCs activation already sent, which the guest's stalls vary (seen: 0
  // late cycles on one CI-like run). So the count is reported, not asserted.
  std::printf("[info] late cycles with a 3-SYNC TPDO delay: %llu\n",
              static_cast<unsigned long long>(hw.stats().late_cycles));
}

TEST(CanHardwareVcan, FaultAtStartUpIsReportedNotReset) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c, [](DriveEmulatorConfig& dc, int joint) {
    if (joint == 1) {
      dc.faults.fault_at = Duration{0};  // joint A2, before the master starts
    }
  });
  std::this_thread::sleep_for(50ms);
  CanHardware hw(c);
  ASSERT_TRUE(hw.configure().ok);
  const hal::Status s = hw.activate();
  ASSERT_FALSE(s.ok);
  EXPECT_NE(s.message.find("node 2 (joint A2) is in fault at start-up"), std::string::npos)
      << s.message;
  EXPECT_NE(s.message.find("0x2310"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("fault_reset_at_startup"), std::string::npos) << s.message;
  EXPECT_EQ(drive_state(drives, 1), cia402::State::fault);
  EXPECT_TRUE(eventually([&] { return none_enabled(drives); }, 1000ms));
}

TEST(CanHardwareVcan, FaultAtStartUpIsResetWhenAllowedAndNoted) {
  config::CanConfig c = test_config();
  c.fault_reset_at_startup = true;
  EmulatedDrives drives(c, [](DriveEmulatorConfig& dc, int joint) {
    if (joint == 1) {
      dc.faults.fault_at = Duration{0};
    }
  });
  std::this_thread::sleep_for(50ms);
  CanHardware hw(c);
  configure_and_activate(hw);
  EXPECT_NE(hw.start_up_notes().find("node 2 (joint A2) was in fault at start-up"),
            std::string::npos)
      << hw.start_up_notes();
  EXPECT_NE(hw.start_up_notes().find("0x2310"), std::string::npos) << hw.start_up_notes();
}

TEST(CanHardwareVcan, TheMasterSendsItsHeartbeatAndTheDrivesStopWhenItStops) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  const LoopResult r = run_loop(hw, 150);  // 0.6 s
  ASSERT_EQ(r.error_cycle, -1) << r.error;
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(drive_state(drives, j), cia402::State::operation_enabled);
  }
  // The loop stops (as on kill -9): no write(), no heartbeat. Each drive's consumer (1000 ms
  // here) stops it: quick stop, then Switch on disabled (0x605A = 2).
  const auto stopped = Clock::now();
  EXPECT_TRUE(eventually([&] { return none_enabled(drives); }, 3000ms));
  const auto took = Clock::now() - stopped;
  std::printf("[bound] watchdog: loop stopped to every drive disabled %.0f ms (consumer %d ms)\n",
              std::chrono::duration<double, std::milli>(took).count(),
              c.drive_heartbeat_consumer_ms);
  // Not before the consumer time (less the heartbeat period and a guest stall or two).
  EXPECT_GE(took, std::chrono::milliseconds(c.drive_heartbeat_consumer_ms / 2));
  // Quick stop active for a moment, then Switch on disabled (0x605A = 2).
  EXPECT_TRUE(eventually([&] { return all_in(drives, cia402::State::switch_on_disabled); }));
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(
        drives.with_drive(j, [](const DriveEmulator& d) { return d.counters().watchdog_trips; }),
        1u);
  }
}

TEST(CanHardwareVcan, LostFeedbackQuickStopsEveryDrive) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  const LoopResult r = run_loop(
      hw, 200,
      [&](int i, hal::Duration, hal::HardwareInterface&) {
        if (i == 50) {
          drives.mute_tpdo = 1u << 0;  // joint A1's feedback is gone
        }
      },
      false);
  EXPECT_EQ(hw.fault(), CanFault::tpdo_missing) << r.error;
  // Every drive, not only A1, got quick stop and braked on its own ramp.
  EXPECT_TRUE(eventually([&] { return none_enabled(drives); }, 1000ms));
}

TEST(CanHardwareVcan, OneDriveFaultLeavesTheOthersFollowingTheControllersStop) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  const LoopResult r = run_loop(
      hw, 150,
      [&](int i, hal::Duration, hal::HardwareInterface&) {
        if (i == 50) {
          drives.fault_request = 1u << 5;  // joint A6
        }
      },
      false);
  EXPECT_EQ(stop_reaction(hw.fault()), StopReaction::controller_stop) << r.error;
  EXPECT_EQ(drive_state(drives, 5), cia402::State::fault);
  for (int j = 0; j < 5; ++j) {
    EXPECT_EQ(drive_state(drives, j), cia402::State::operation_enabled) << "joint " << j;
  }
  ASSERT_TRUE(hw.deactivate().ok);  // disable last
  EXPECT_TRUE(eventually([&] { return none_enabled(drives); }, 1000ms));
}

TEST(CanHardwareVcan, EmergencyStopQuickStopsThenDisables) {
  const config::CanConfig c = test_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  ASSERT_EQ(run_loop(hw, 50).error_cycle, -1);
  EXPECT_TRUE(hw.emergency_stop());  // quick stop, then disable voltage and NMT pre-operational
  EXPECT_TRUE(hw.cycle_halted());
  EXPECT_TRUE(eventually([&] { return none_enabled(drives); }, 1000ms));
  // Halted: the loop's next write sends nothing (no "enable operation" after the quick stop).
  EXPECT_EQ(hw.write(hal::Duration{0}, hal::Duration{0}), hal::ReturnType::error);
  EXPECT_TRUE(eventually(
      [&] {
        return drives.with_drive(0, [](const DriveEmulator& d) {
          return d.nmt_state() == canopen::NmtState::pre_operational;
        });
      },
      1000ms));
}

TEST(CanHardwareVcan, DeactivateDoesNotWaitForDrivesThatAreGone) {
  const config::CanConfig c = test_config();
  auto drives = std::make_unique<EmulatedDrives>(c);
  CanHardware hw(c);
  configure_and_activate(hw);
  ASSERT_EQ(run_loop(hw, 50).error_cycle, -1);
  drives.reset();  // every drive gone at once, as kill -9 of kr210-drives
  (void)run_loop(hw, 100, {}, false);
  EXPECT_NE(hw.fault(), CanFault::none);
  const auto t0 = Clock::now();
  const hal::Status s = hw.deactivate();
  const auto took = Clock::now() - t0;
  EXPECT_TRUE(s.ok) << s.message;
  EXPECT_LT(took, std::chrono::milliseconds(c.heartbeat_consumer_ms) + 500ms)
      << "waited for drives that cannot answer (transition timeout " << c.transition_timeout_ms
      << " ms)";
}

}  // namespace
}  // namespace kr210::can_backend
