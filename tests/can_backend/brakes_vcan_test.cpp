// Brakes on the drive bus, end to end in the guest (tools/vcan-tests): the realtime controller
// over CanHardware on vcan0, against six emulated drives (the DriveEmulator that kr210-drives
// runs) of which two have master-managed brakes (0x60FE in RPDO2) and one a drive-managed brake.
// With hold_with_brake the brakes engage and the drives disable after standing still, the next
// motion enables and releases first, and the position trace has no step.
#include "emulated_drives.hpp"
#include "kr210/can_backend/can_hardware.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

// A namespace of its own: the unity build puts this file beside the other suites.
namespace kr210::can_backend::brakes_test {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using testing_support::EmulatedDrives;
using testing_support::eventually;

constexpr int kMasterA = 0;  // joints with master-managed brakes (0-based)
constexpr int kMasterB = 1;
constexpr int kDriveManaged = 2;
constexpr double kHoldAfterS = 0.4;

config::CanConfig brake_config() {
  config::CanConfig c = testing_support::test_config();
  c.tpdo_timeout_cycles = 60;  // the guest stalls; these checks are not what is tested here
  c.heartbeat_consumer_ms = 1000;
  config::CanPdoConfig outputs;
  outputs.number = 2;
  outputs.transmission_type = 1;
  outputs.entries.push_back({0x60FE, 1, 32});
  c.rpdo.push_back(outputs);
  for (const int j : {kMasterA, kMasterB}) {
    c.nodes[static_cast<std::size_t>(j)].brake = {config::CanBrakeMode::master, 80, 60};
  }
  c.nodes[kDriveManaged].brake = {config::CanBrakeMode::drive, 50, 40};
  c.hold_with_brake = true;
  c.hold_after_s = kHoldAfterS;
  return c;
}

/// Records, on the control thread, the command written in the previous cycle, the measured
/// position and the backend's hold state (preallocated: the cycle must not allocate).
class Recorder final : public control::CycleHook {
 public:
  struct Sample {
    hal::JointVector command;
    hal::JointVector measured;
    hal::HoldState hold = hal::HoldState::released;
  };
  explicit Recorder(const hal::HardwareInterface& hw) : hw_(hw) { samples_.reserve(kMax); }
  control::HookResult update(const control::CycleContext& ctx, const hal::JointState& measured,
                             control::JointState& /*setpoint*/) noexcept override {
    if (samples_.size() < kMax && ctx.last_command != nullptr) {
      samples_.push_back({ctx.last_command->q, measured.position_rad, hw_.hold_state()});
    }
    return {};
  }
  /// After the loop has stopped.
  [[nodiscard]] const std::vector<Sample>& samples() const { return samples_; }

 private:
  static constexpr std::size_t kMax = 20000;
  const hal::HardwareInterface& hw_;
  std::vector<Sample> samples_;
};

/// What the test thread saw of the drives and the controller, polled every few ms.
struct Observed {
  bool disabled_with_brake_open = false;  // a master-braked drive out of OE with its brake open
  bool held_seen = false;
  bool all_switched_on_while_held = true;
  bool brakes_closed_while_held = true;
};

double peak_velocity(const control::Trajectory& t, int joint) {
  double peak = 0.0;
  control::JointState s;
  for (double time = 0.0; time <= t.duration_s(); time += 1e-3) {
    t.sample(time, s);
    peak = std::max(peak, std::abs(s.qd[joint]));
  }
  return peak;
}

TEST(CanBrakesVcan, BrakesEngageAfterStandingStillAndReleaseWithoutAPositionJump) {
  const config::CanConfig c = brake_config();
  EmulatedDrives drives(c);
  CanHardwareOptions options;
  options.control_period = 4ms;
  CanHardware hw(c, options);
  config::RobotConfig robot;
  robot.model = kinematics::kr210_defaults();
  config::ControllerConfig cc;
  cc.backend = "can";
  cc.rate_hz = 250;
  cc.telemetry.enabled = false;
  cc.realtime.lock_memory = false;
  cc.safety.feedback_timeout_cycles = 125;  // the software-emulated guest stalls
  cc.overrun.max_consecutive = 1000;
  Recorder recorder(hw);
  control::Controller controller(robot, cc, hw);
  controller.set_cycle_hook(&recorder);
  controller.configure();
  controller.activate();
  ASSERT_TRUE(hw.supports_hold());
  EXPECT_DOUBLE_EQ(hw.hold_after_s(), kHoldAfterS);
  controller.start_realtime();

  Observed seen;
  auto observe = [&] {
    const control::ControllerStatus s = controller.status();
    for (const int j : {kMasterA, kMasterB}) {
      drives.with_drive(j, [&](const DriveEmulator& d) {
        if (d.state() != cia402::State::operation_enabled && d.brake_open()) {
          seen.disabled_with_brake_open = true;
        }
        if (s.hold == hal::HoldState::held && d.brake_open()) {
          seen.brakes_closed_while_held = false;
        }
        return 0;
      });
    }
    if (s.hold == hal::HoldState::held) {
      seen.held_seen = true;
      for (int j = 0; j < 6; ++j) {
        drives.with_drive(j, [&](const DriveEmulator& d) {
          seen.all_switched_on_while_held =
              seen.all_switched_on_while_held && d.state() == cia402::State::switched_on;
          return 0;
        });
      }
    }
    return s;
  };
  auto wait_for = [&](auto&& done, std::chrono::seconds timeout) {
    const auto end = Clock::now() + timeout;
    control::ControllerStatus s = observe();
    while (!done(s) && Clock::now() < end) {
      std::this_thread::sleep_for(2ms);
      s = observe();
    }
    return s;
  };

  // 1. A short motion of the braked joints, released from the start.
  const hal::JointVector q0 = controller.status().q_cmd;
  hal::JointVector q1 = q0;
  q1[kMasterA] += 0.05;
  q1[kMasterB] -= 0.04;
  q1[kDriveManaged] += 0.03;
  control::JointState from;
  from.q = q0;
  control::Trajectory first;
  ASSERT_EQ(control::plan_ptp(robot.model.limits, from, q1, 0.2, first), control::PlanStatus::ok);
  const control::SubmitResult id1 = controller.submit(first);
  ASSERT_TRUE(id1.ok());
  control::ControllerStatus s = wait_for(
      [&](const control::ControllerStatus& st) { return st.last_finished_id == id1.id; }, 30s);
  ASSERT_EQ(s.last_finished_id, id1.id) << s.fault.message.data();
  const auto done_at = Clock::now();

  // 2. Standing still: engaged and disabled after hold_after_s (timing bounded loosely).
  s = wait_for([](const control::ControllerStatus& st) { return st.hold == hal::HoldState::held; },
               30s);
  ASSERT_EQ(s.hold, hal::HoldState::held) << s.fault.message.data();
  const double held_after_s = std::chrono::duration<double>(Clock::now() - done_at).count();
  EXPECT_GE(held_after_s, kHoldAfterS);  // never before the standstill time
  for (int i = 0; i < 50; ++i) {         // 100 ms held: it stays so, drives disabled
    s = observe();
    std::this_thread::sleep_for(2ms);
  }
  EXPECT_EQ(s.hold, hal::HoldState::held);
  EXPECT_TRUE(seen.held_seen);
  EXPECT_TRUE(seen.all_switched_on_while_held) << "a drive was not disabled while held";
  EXPECT_TRUE(seen.brakes_closed_while_held) << "a master-managed brake was open while held";
  for (const int j : {kMasterA, kMasterB, kDriveManaged}) {
    EXPECT_FALSE(drives.with_drive(j, [](const DriveEmulator& d) { return d.brake_open(); }))
        << "joint " << j;
  }

  // 3. The next motion, planned from the held command: enable, release, then move.
  control::JointState held;
  held.q = controller.status().q_cmd;
  control::Trajectory second;
  ASSERT_EQ(control::plan_ptp(robot.model.limits, held, q0, 0.2, second), control::PlanStatus::ok);
  const control::SubmitResult id2 = controller.submit(second);
  ASSERT_TRUE(id2.ok());
  s = wait_for([&](const control::ControllerStatus& st) { return st.last_finished_id == id2.id; },
               30s);
  ASSERT_EQ(s.last_finished_id, id2.id) << s.fault.message.data();
  EXPECT_FALSE(s.fault.latched()) << s.fault.message.data();
  EXPECT_EQ(s.hold, hal::HoldState::released);
  bool accepted = false;
  bool released_before_accepted = false;
  bool rejected = false;
  control::Event e;
  while (controller.poll_event(e)) {
    released_before_accepted =
        released_before_accepted || (e.kind == control::EventKind::brakes_released && !accepted);
    accepted = accepted || (e.kind == control::EventKind::motion_accepted && e.motion_id == id2.id);
    rejected = rejected || e.kind == control::EventKind::motion_rejected;
  }
  EXPECT_TRUE(accepted);
  EXPECT_TRUE(released_before_accepted);
  EXPECT_FALSE(rejected);
  controller.shutdown();

  // Drive side: nothing was ever commanded against a closed brake, no following error, and a
  // master-braked drive never left Operation enabled with its brake open.
  for (int j = 0; j < 6; ++j) {
    drives.with_drive(j, [&](const DriveEmulator& d) {
      EXPECT_EQ(d.counters().setpoints_against_brake, 0u) << "joint " << j;
      EXPECT_EQ(d.state(), cia402::State::switch_on_disabled) << "joint " << j;
      EXPECT_FALSE(d.brake_open() && j <= kDriveManaged) << "joint " << j << " ends braked";
      return 0;
    });
  }
  for (const int j : {kMasterA, kMasterB}) {
    // Opened at activation and for the second motion, closed as often (the hold after the first
    // motion, and at the end: by a second hold or by the shutdown).
    const auto counters = drives.with_drive(j, [](const DriveEmulator& d) { return d.counters(); });
    EXPECT_EQ(counters.brake_releases, 2u) << "joint " << j;
    EXPECT_EQ(counters.brake_engagements, counters.brake_releases) << "joint " << j;
  }
  EXPECT_FALSE(seen.disabled_with_brake_open);
  EXPECT_EQ(hw.fault(), CanFault::none) << hw.error_message();

  // The trace: consecutive commands and measurements never step by more than the planned
  // motion gives in one 4 ms period (a guest stall of 0.1 s is allowed for the measurement)
  // plus 1e-4 rad; through the whole hold, and at the first command after the release, the
  // command equals the measured position.
  const auto& samples = recorder.samples();
  ASSERT_GT(samples.size(), 200u);
  std::array<double, 6> vmax{};
  for (const int j : {kMasterA, kMasterB, kDriveManaged}) {
    vmax[static_cast<std::size_t>(j)] = std::max(peak_velocity(first, j), peak_velocity(second, j));
  }
  std::size_t release_index = 0;
  double worst_hold_gap = 0.0;
  for (std::size_t i = 1; i < samples.size(); ++i) {
    const Recorder::Sample& a = samples[i - 1];
    const Recorder::Sample& b = samples[i];
    for (const int j : {kMasterA, kMasterB, kDriveManaged}) {
      const double v = vmax[static_cast<std::size_t>(j)];
      ASSERT_LE(std::abs(b.command[j] - a.command[j]), v * 0.004 * 1.01 + 1e-4)
          << "command step at sample " << i << " joint " << j;
      ASSERT_LE(std::abs(b.measured[j] - a.measured[j]), v * 0.1 + 1e-4)
          << "measured step at sample " << i << " joint " << j;
    }
    if (b.hold != hal::HoldState::released) {
      worst_hold_gap = std::max(worst_hold_gap, (b.command - b.measured).cwiseAbs().maxCoeff());
    }
    if (a.hold == hal::HoldState::releasing && b.hold == hal::HoldState::released) {
      release_index = i;
    }
  }
  EXPECT_LT(worst_hold_gap, 1e-4);
  double worst_step_excess = -1.0;  // the largest command step beyond the planned motion's
  for (std::size_t i = 1; i < samples.size(); ++i) {
    for (const int j : {kMasterA, kMasterB, kDriveManaged}) {
      worst_step_excess =
          std::max(worst_step_excess, std::abs(samples[i].command[j] - samples[i - 1].command[j]) -
                                          vmax[static_cast<std::size_t>(j)] * 0.004);
    }
  }
  ASSERT_GT(release_index, 0u) << "no release in the trace";
  ASSERT_LT(release_index + 1, samples.size());
  // The first command written after the release is where the brakes held the arm.
  EXPECT_LT(
      (samples[release_index + 1].command - samples[release_index].measured).cwiseAbs().maxCoeff(),
      1e-4);
  EXPECT_LT((samples[release_index].measured - held.q).cwiseAbs().maxCoeff(), 1e-4);
  const double release_jump =
      (samples[release_index + 1].command - samples[release_index].measured).cwiseAbs().maxCoeff();
  std::printf(
      "  held %.3f s after the motion ended (hold_after_s %.1f), %zu samples; |command - "
      "measured| while held <= %.2e rad, at the release %.2e rad; largest command step beyond "
      "the plan's %.2e rad\n",
      held_after_s, kHoldAfterS, samples.size(), worst_hold_gap, release_jump, worst_step_excess);
}

/// `cycles` bus cycles of read + write at the bus rate, holding the command; false on an error.
bool hold_cycles(CanHardware& hw, int cycles) {
  const auto period = 4ms;
  auto next = Clock::now();
  bool ok = true;
  for (int i = 0; i < cycles; ++i) {
    const auto t = std::chrono::duration_cast<hal::Duration>(Clock::now().time_since_epoch());
    ok = hw.read(t, period) == hal::ReturnType::ok && ok;
    ok = hw.write(t, period) == hal::ReturnType::ok && ok;
    next += period;
    std::this_thread::sleep_until(next);
  }
  return ok;
}

TEST(CanBrakesVcan, AFaultReactionAndTheEmergencyStopEngageTheMasterManagedBrakes) {
  const config::CanConfig c = brake_config();
  EmulatedDrives drives(c);
  CanHardware hw(c);
  ASSERT_TRUE(hw.configure().ok);
  const hal::Status a = hw.activate();
  ASSERT_TRUE(a.ok) << a.message;
  ASSERT_TRUE(hold_cycles(hw, 25)) << hw.error_message();
  auto output = [&](int j) {
    return drives.with_drive(j, [](const DriveEmulator& d) {
      return d.dictionary().get(kObjDigitalOutputs, 1) & kBrakeOutputBit;
    });
  };
  auto open = [&](int j) {
    return drives.with_drive(j, [](const DriveEmulator& d) { return d.brake_open(); });
  };
  // Released after the activation (release_ms and the two cycles have passed).
  for (const int j : {kMasterA, kMasterB}) {
    EXPECT_EQ(output(j), 0u) << "joint " << j;
    EXPECT_TRUE(open(j)) << "joint " << j;
  }
  // A fault of one braked drive: it gets quick stop with its brake engaged; the other keeps
  // following the controller (released) while the bus still works.
  drives.fault_request = 1u << kMasterA;
  (void)hold_cycles(hw, 25);
  EXPECT_EQ(hw.fault(), CanFault::emcy) << hw.error_message();
  EXPECT_EQ(output(kMasterA), kBrakeOutputBit);
  EXPECT_TRUE(eventually([&] { return !open(kMasterA); }, 1000ms));
  EXPECT_EQ(output(kMasterB), 0u);
  // The crash handler's emergency stop: every master-managed brake engaged with the quick stop.
  EXPECT_TRUE(hw.emergency_stop());
  EXPECT_TRUE(
      eventually([&] { return output(kMasterB) == kBrakeOutputBit && !open(kMasterB); }, 1000ms));
  (void)hw.deactivate();
  for (const int j : {kMasterA, kMasterB}) {
    EXPECT_FALSE(open(j)) << "joint " << j;
  }
}

}  // namespace
}  // namespace kr210::can_backend::brakes_test
