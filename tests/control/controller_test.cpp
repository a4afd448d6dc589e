// The Controller in stepped mode against the loopback machine: motions, events, telemetry,
// allocation freedom, and every fault path (latched reason, stop, refusal, acknowledge).
#include "kr210/control/controller.hpp"
#include "alloc_guard.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/hal/loopback.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace kr210::control {
namespace {

config::RobotConfig robot() {
  config::RobotConfig r;
  r.model = kinematics::kr210_defaults();
  return r;
}

config::ControllerConfig stepped_config(const std::string& telemetry_name = "") {
  config::ControllerConfig c;
  c.backend = "loopback";
  c.rate_hz = 1000.0;
  c.telemetry.enabled = !telemetry_name.empty();
  c.telemetry.path = ::testing::TempDir() + telemetry_name;
  c.telemetry.ring_capacity = 1024;  // small: stepped mode must wait for the writer, not drop
  return c;
}

JointVector home() {
  JointVector q;
  q << 0.0, 0.2, -0.2, 0.0, 0.5, 0.0;
  return q;
}

JointVector target_a() {
  JointVector q;
  q << 0.8, 0.4, -0.5, 0.6, -0.4, 1.0;
  return q;
}

Trajectory ptp(const JointVector& from, const JointVector& to, double speed = 1.0) {
  JointState start;
  start.q = from;
  Trajectory t;
  EXPECT_EQ(plan_ptp(kinematics::kr210_defaults().limits, start, to, speed, t), PlanStatus::ok);
  return t;
}

std::vector<Event> drain(Controller& c) {
  std::vector<Event> events;
  Event e;
  while (c.poll_event(e)) {
    events.push_back(e);
  }
  return events;
}

bool has_event(const std::vector<Event>& events, EventKind kind) {
  for (const auto& e : events) {
    if (e.kind == kind) {
      return true;
    }
  }
  return false;
}

bool within_limits(const JointVector& q) {
  const auto l = kinematics::kr210_defaults().limits;
  for (int j = 0; j < 6; ++j) {
    if (!(q[j] >= l.lower_rad[j] - 1e-9 && q[j] <= l.upper_rad[j] + 1e-9)) {
      return false;
    }
  }
  return true;
}

// Rows of a telemetry file (header excluded), each split into numbers.
std::vector<std::vector<double>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::size_t start = 0;
    while (start <= line.size()) {
      const std::size_t comma = std::min(line.find(',', start), line.size());
      row.push_back(std::stod(line.substr(start, comma - start)));
      start = comma + 1;
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

constexpr std::size_t kColPhase = 2, kColSafety = 3, kColCount = 52;

struct Rig {
  explicit Rig(const std::string& telemetry = "") : config(stepped_config(telemetry)) {}
  void start() {
    controller.configure();
    controller.activate();
  }
  bool run_to_rest(std::uint64_t max_cycles = 20000) {
    controller.run_until([](const ControllerStatus& s) { return s.cycle > 0 && s.at_rest(); },
                         max_cycles);
    return controller.status().at_rest();
  }
  config::RobotConfig robot_config = robot();
  config::ControllerConfig config;
  hal::LoopbackHardware hw{home()};
  Controller controller{robot_config, config, hw};
};

TEST(ControllerStepped, PtpRunsToItsTargetWithOneTelemetryRowPerCycle) {
  Rig rig("kr210_ctl_ptp.csv");
  rig.start();
  const SubmitResult id = rig.controller.submit(ptp(rig.controller.status().q_cmd, target_a()));
  ASSERT_TRUE(id.ok()) << id.error;
  const auto cycles = rig.controller.run_until(
      [&](const ControllerStatus& s) { return s.last_finished_id == id.id; }, 20000);
  const ControllerStatus s = rig.controller.status();
  EXPECT_LT(cycles, 20000u);
  EXPECT_TRUE((s.q_cmd - target_a()).cwiseAbs().maxCoeff() < 1e-9);
  EXPECT_TRUE((s.q - target_a()).cwiseAbs().maxCoeff() < 1e-3);
  EXPECT_EQ(s.phase, Phase::done);
  EXPECT_EQ(s.safety, SafetyState::ok);
  EXPECT_FALSE(s.fault.latched());
  const auto events = drain(rig.controller);
  ASSERT_GE(events.size(), 3u);
  EXPECT_EQ(events[0].kind, EventKind::motion_accepted);
  EXPECT_EQ(events[1].kind, EventKind::phase_changed);
  EXPECT_EQ(events[1].phase, Phase::user_motion);
  EXPECT_TRUE(has_event(events, EventKind::sequence_done));
  const StatsReport stats = rig.controller.statistics();
  EXPECT_EQ(stats.overruns, 0u);
  EXPECT_DOUBLE_EQ(stats.wakeup.max_us, 0.0);  // stepped: no sleeping, latency 0
  EXPECT_GT(stats.compute.count, 0u);

  rig.controller.shutdown();
  const std::uint64_t total = rig.controller.statistics().cycles;
  EXPECT_EQ(rig.controller.telemetry_rows_written(), total);
  const auto rows = read_csv(rig.config.telemetry.path);
  ASSERT_EQ(rows.size(), total);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), kColCount) << i;
    ASSERT_EQ(rows[i][1], static_cast<double>(i));                 // cycle
    ASSERT_NEAR(rows[i][0], static_cast<double>(i) * 1e-3, 1e-9);  // t_s
  }
  std::remove(rig.config.telemetry.path.c_str());
}

TEST(ControllerStepped, PickAndPlaceSequenceWithGripperStepsCompletes) {
  Rig rig;
  rig.start();
  MotionSequence seq;
  seq.add_ptp(target_a(), Phase::to_pregrasp);
  seq.add_gripper(motion::GripperAction::close, Phase::grasp);
  seq.add_ptp(home(), Phase::to_bin);
  seq.add_gripper(motion::GripperAction::open, Phase::release);
  seq.add_wait(0.05, Phase::retreat);
  seq.add_ptp(target_a(), Phase::home);
  ASSERT_TRUE(seq.plan(rig.robot_config.model, rig.controller.status().q_cmd, 1.0, 0.001).ok());
  const SubmitResult id = rig.controller.submit(seq);
  ASSERT_TRUE(id.ok());
  seq.clear();  // the controller holds its own copy
  rig.controller.run_until([&](const ControllerStatus& s) { return s.last_finished_id == id.id; },
                           60000);
  const ControllerStatus s = rig.controller.status();
  EXPECT_EQ(s.phase, Phase::done) << phase_name(s.phase);
  EXPECT_EQ(s.runner, RunnerStatus::done);
  EXPECT_TRUE((s.q_cmd - target_a()).cwiseAbs().maxCoeff() < 1e-9);
  const auto events = drain(rig.controller);
  std::vector<Phase> phases;
  int steps_finished = 0;
  for (const auto& e : events) {
    if (e.kind == EventKind::phase_changed) {
      phases.push_back(e.phase);
      if (e.previous_phase != Phase::idle) {
        EXPECT_GT(e.duration_s, 0.0);
      }
    }
    steps_finished += e.kind == EventKind::step_finished ? 1 : 0;
  }
  const std::vector<Phase> expected = {Phase::to_pregrasp, Phase::grasp,   Phase::to_bin,
                                       Phase::release,     Phase::retreat, Phase::home,
                                       Phase::done};
  EXPECT_EQ(phases, expected);
  EXPECT_EQ(steps_finished, 5);
}

TEST(ControllerStepped, SteppedRunsAreDeterministic) {
  std::vector<JointVector> runs[2];
  for (auto& run : runs) {
    Rig rig;
    rig.start();
    ASSERT_TRUE(rig.controller.submit(ptp(home(), target_a(), 0.7)).ok());
    for (int k = 0; k < 1500; ++k) {
      ASSERT_TRUE(rig.controller.step());
      run.push_back(rig.controller.status().q_cmd);
    }
  }
  for (std::size_t k = 0; k < runs[0].size(); ++k) {
    ASSERT_EQ(runs[0][k], runs[1][k]) << k;  // bit for bit
  }
}

// A moving target: IK of a pose that circles around the current gripper pose, every cycle.
class MovingTargetIk : public CycleHook {
 public:
  explicit MovingTargetIk(const kinematics::RobotModel& model) : model_(model) {}
  void on_cycle(double t_s, const hal::JointState&, JointState& setpoint) noexcept override {
    kinematics::Pose target = kinematics::forward(model_, setpoint.q);
    target.translation() +=
        Eigen::Vector3d(0.05 * std::cos(6.0 * t_s), 0.05 * std::sin(6.0 * t_s), 0.0);
    if (kinematics::inverse(model_, target, setpoint.q, result_) == kinematics::IkStatus::ok &&
        kinematics::select_nearest(model_, result_, setpoint.q).has_value()) {
      ++solved;
    }
  }
  std::uint64_t solved = 0;

 private:
  const kinematics::RobotModel& model_;
  kinematics::IkResult result_{};
};

TEST(ControllerStepped, HundredThousandCyclesAllocateNothing) {
  Rig rig("kr210_ctl_alloc.csv");
  MovingTargetIk hook(rig.robot_config.model);
  rig.controller.set_cycle_hook(&hook);
  rig.start();
  std::uint64_t allocations = 0;
  std::uint64_t cycles = 0;
  bool forward = true;
  // 100,000 cycles in optimised builds; the unoptimised sanitizer build runs a fifth.
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
  constexpr std::uint64_t kCycles = 100000;
#else
  constexpr std::uint64_t kCycles = 20000;
#endif
  while (cycles < kCycles) {
    const JointVector goal = forward ? target_a() : home();
    forward = !forward;
    // Planning and submitting allocate (non-real-time side); the cycles must not.
    ASSERT_TRUE(rig.controller.submit(ptp(rig.controller.status().q_cmd, goal)).ok());
    const std::uint64_t id = rig.controller.status().motion_id + 1;
    testing::AllocGuard guard;
    cycles += rig.controller.run_until(
        [&](const ControllerStatus& s) { return s.last_finished_id >= id; }, kCycles - cycles);
    allocations += guard.allocations();
    drain(rig.controller);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GE(cycles, kCycles);
  EXPECT_GT(hook.solved, kCycles * 9 / 10);
  rig.controller.shutdown();
  EXPECT_EQ(rig.controller.telemetry_rows_written(), rig.controller.statistics().cycles);
  EXPECT_EQ(rig.controller.statistics().telemetry_dropped, 0u);
  std::remove(rig.config.telemetry.path.c_str());
}

TEST(ControllerStepped, RequestStopBrakesToRestWithTheStopPhaseRecorded) {
  Rig rig("kr210_ctl_stop.csv");
  rig.start();
  const Trajectory motion = ptp(home(), target_a());
  ASSERT_TRUE(rig.controller.submit(motion).ok());
  rig.controller.run_until([](const ControllerStatus& s) { return s.t_s >= 0.6; });
  const double speed_before = rig.controller.status().qd_cmd.cwiseAbs().maxCoeff();
  EXPECT_GT(speed_before, 0.1);
  ASSERT_TRUE(rig.controller.request_stop());
  ASSERT_TRUE(rig.controller.step());
  EXPECT_EQ(rig.controller.status().safety, SafetyState::stopping);
  EXPECT_EQ(rig.controller.status().phase, Phase::stopping);
  ASSERT_TRUE(rig.run_to_rest());
  const ControllerStatus s = rig.controller.status();
  EXPECT_EQ(s.safety, SafetyState::ok);
  EXPECT_EQ(s.qd_cmd.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_TRUE(within_limits(s.q_cmd));
  EXPECT_GT((s.q_cmd - target_a()).cwiseAbs().maxCoeff(), 0.05);  // stopped short of the target
  const auto events = drain(rig.controller);
  EXPECT_TRUE(has_event(events, EventKind::stop_requested));
  EXPECT_TRUE(has_event(events, EventKind::stopped));
  EXPECT_FALSE(has_event(events, EventKind::sequence_done));
  rig.controller.shutdown();
  const auto rows = read_csv(rig.config.telemetry.path);
  int stopping_rows = 0;
  for (const auto& row : rows) {
    stopping_rows += row[kColPhase] == 11.0 && row[kColSafety] == 1.0 ? 1 : 0;
  }
  EXPECT_GT(stopping_rows, 10);
  std::remove(rig.config.telemetry.path.c_str());
}

TEST(ControllerStepped, RefusesMotionsThatDoNotFit) {
  Rig rig;
  MotionSequence unplanned;
  unplanned.add_ptp(target_a(), Phase::to_pregrasp);
  EXPECT_FALSE(rig.controller.submit(unplanned).ok());  // not active yet
  rig.start();
  EXPECT_FALSE(rig.controller.submit(unplanned).ok());  // not planned
  // Starting elsewhere than the current command.
  ASSERT_TRUE(rig.controller.submit(ptp(target_a(), home())).ok());
  rig.controller.step();
  auto events = drain(rig.controller);
  ASSERT_TRUE(has_event(events, EventKind::motion_rejected));
  // Busy.
  ASSERT_TRUE(rig.controller.submit(ptp(home(), target_a())).ok());
  rig.controller.step();
  ASSERT_TRUE(rig.controller.submit(ptp(home(), target_a())).ok());
  rig.controller.step();
  events = drain(rig.controller);
  ASSERT_TRUE(has_event(events, EventKind::motion_accepted));
  ASSERT_TRUE(has_event(events, EventKind::motion_rejected));
  EXPECT_EQ(rig.controller.status().motion, MotionMode::trajectory);
}

// ---- Faults: each latches its reason, the arm comes to rest within limits, motion is refused
// until the fault is acknowledged.

struct FaultCase {
  Rig rig;
  // Starts a PTP and runs 0.5 s into it.
  void start_moving() {
    rig.start();
    ASSERT_TRUE(rig.controller.submit(ptp(home(), target_a())).ok());
    rig.controller.run_until([](const ControllerStatus& s) { return s.t_s >= 0.5; });
    ASSERT_FALSE(rig.controller.status().fault.latched());
  }
  // Runs to rest and checks the common fault behaviour.
  FaultInfo expect_fault_and_rest(FaultReason reason) {
    rig.controller.run_until([](const ControllerStatus& s) { return s.fault.latched(); }, 1000);
    const FaultInfo fault = rig.controller.status().fault;
    EXPECT_EQ(fault.reason, reason) << to_string(fault.reason) << ": " << fault.message.data();
    EXPECT_TRUE(rig.run_to_rest());
    rig.controller.run_until([](const ControllerStatus&) { return false; }, 50);
    const ControllerStatus s = rig.controller.status();
    EXPECT_EQ(s.safety, SafetyState::fault);
    EXPECT_EQ(s.qd_cmd.cwiseAbs().maxCoeff(), 0.0);
    EXPECT_TRUE(within_limits(s.q_cmd)) << s.q_cmd.transpose();
    const auto events = drain(rig.controller);
    EXPECT_TRUE(has_event(events, EventKind::fault_latched));
    // Motion is refused while the fault is latched.
    EXPECT_TRUE(rig.controller.submit(ptp(s.q_cmd, home())).ok());
    rig.controller.step();
    EXPECT_TRUE(has_event(drain(rig.controller), EventKind::motion_rejected));
    EXPECT_EQ(rig.controller.status().motion,
              is_backend_fault(reason) ? MotionMode::holding : MotionMode::idle);
    return fault;
  }
  // Acknowledges and checks that a new motion is accepted.
  void expect_recovery() {
    ASSERT_TRUE(rig.controller.acknowledge_fault());
    rig.controller.step();
    EXPECT_TRUE(has_event(drain(rig.controller), EventKind::fault_acknowledged));
    EXPECT_FALSE(rig.controller.status().fault.latched());
    const JointVector from = rig.controller.status().q_cmd;
    ASSERT_TRUE(rig.controller.submit(ptp(from, home(), 1.0)).ok());
    rig.controller.step();
    EXPECT_TRUE(has_event(drain(rig.controller), EventKind::motion_accepted));
    EXPECT_EQ(rig.controller.status().motion, MotionMode::trajectory);
  }
};

TEST(ControllerFault, NanCommandStopsFromTheLastGoodCommand) {
  FaultCase f;
  f.rig.start();
  // A table trajectory (as a LIN move would be) with a NaN in the middle of the motion.
  const Trajectory motion = ptp(home(), target_a());
  std::vector<JointState> table;
  for (double t = 0.0; t < motion.duration_s(); t += 0.001) {
    JointState s;
    motion.sample(t, s);
    table.push_back(s);
  }
  table.push_back(motion.end_state());
  table[table.size() / 2].q[3] = std::numeric_limits<double>::quiet_NaN();
  Trajectory bad;
  bad.set_table(table, 0.001);
  ASSERT_TRUE(f.rig.controller.submit(bad).ok());
  const FaultInfo fault = f.expect_fault_and_rest(FaultReason::command_not_finite);
  EXPECT_EQ(fault.joint, 3);
  f.expect_recovery();
}

TEST(ControllerFault, LimitViolationIsCaughtWhileTheArmCanStillStopInside) {
  FaultCase f;
  f.rig.start();
  // Planned against wider limits than the robot's: the motion runs through joint 2's limit.
  kinematics::JointLimits wide = kinematics::kr210_defaults().limits;
  const double upper = wide.upper_rad[1];
  wide.upper_rad[1] += 1.0;
  JointVector goal = home();
  goal[1] = upper + 0.5;
  JointState start;
  start.q = home();
  Trajectory through;
  ASSERT_EQ(plan_ptp(wide, start, goal, 1.0, through), PlanStatus::ok);
  ASSERT_TRUE(f.rig.controller.submit(through).ok());
  const FaultInfo fault = f.expect_fault_and_rest(FaultReason::command_stop_distance);
  EXPECT_EQ(fault.joint, 1);
  EXPECT_LE(f.rig.controller.status().q_cmd[1], upper);
  f.expect_recovery();
}

TEST(ControllerFault, StaleFeedbackLatchesAfterTheTimeout) {
  FaultCase f;
  f.start_moving();
  const std::uint64_t frozen_at = f.rig.controller.status().cycle;
  f.rig.hw.freeze_stamp(true);
  const FaultInfo fault = f.expect_fault_and_rest(FaultReason::feedback_stale);
  // Stamp of cycle frozen_at - 1 is the last fresh one; 10 periods of age are still tolerated.
  EXPECT_EQ(fault.cycle, frozen_at + 10);
  f.rig.hw.freeze_stamp(false);
  f.expect_recovery();
}

TEST(ControllerFault, FollowingErrorNamesTheJoint) {
  FaultCase f;
  f.start_moving();
  f.rig.hw.set_position_offset(2, 0.08);
  const FaultInfo fault = f.expect_fault_and_rest(FaultReason::following_error);
  EXPECT_EQ(fault.joint, 2);
  EXPECT_NEAR(fault.value, 0.08, 1e-9);
  f.rig.hw.set_position_offset(2, 0.0);
  f.expect_recovery();
}

TEST(ControllerFault, BackendReadErrorHoldsPositionWithTheBackendMessage) {
  FaultCase f;
  f.start_moving();
  const JointVector at_fault = f.rig.controller.status().q_cmd;
  f.rig.hw.inject_read_error("node 4: heartbeat lost");
  const FaultInfo fault = f.expect_fault_and_rest(FaultReason::backend_read_error);
  EXPECT_NE(std::string(fault.message.data()).find("node 4: heartbeat lost"), std::string::npos)
      << fault.message.data();
  // Hold: the last commanded position, not a stop trajectory.
  EXPECT_EQ(f.rig.controller.status().q_cmd, at_fault);
  f.rig.hw.inject_read_error(nullptr);
  f.expect_recovery();
}

TEST(ControllerFault, BackendWriteErrorIsAFaultToo) {
  FaultCase f;
  f.start_moving();
  f.rig.hw.inject_write_error("bus off");
  const FaultInfo fault = f.expect_fault_and_rest(FaultReason::backend_write_error);
  EXPECT_NE(std::string(fault.message.data()).find("bus off"), std::string::npos);
  f.rig.hw.inject_write_error(nullptr);
  f.expect_recovery();
}

TEST(ControllerFault, NanFeedbackIsAStateFault) {
  FaultCase f;
  f.start_moving();
  f.rig.hw.inject_nan(5, true);
  const FaultInfo fault = f.expect_fault_and_rest(FaultReason::state_not_finite);
  EXPECT_EQ(fault.joint, 5);
}

}  // namespace
}  // namespace kr210::control
