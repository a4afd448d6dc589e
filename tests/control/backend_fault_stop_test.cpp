// A fault of one drive on a bus that still works (hal::HardwareInterface::
// commands_followed_after_error()): the healthy axes come to rest on the jerk-limited stop, with
// no step in commanded velocity, instead of the command freezing at full speed; a backend that
// cannot carry the stop still gets the hold.
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace kr210::control {
namespace {
namespace backend_fault_stop_test {  // this file's helpers (the tests build as one unity source)

// An ideal machine whose read() fails from cycle `fail_at` on, as one drive's EMCY would.
class FaultingHardware final : public hal::HardwareInterface {
 public:
  FaultingHardware(int fail_at, bool followed) : fail_at_(fail_at), followed_(followed) {}
  const char* name() const noexcept override { return "faulting"; }
  hal::Status configure() override { return hal::Status::success(); }
  hal::Status activate() override {
    state_ = hal::JointState{};
    command_ = hal::JointCommand{};
    return hal::Status::success();
  }
  hal::Status deactivate() override { return hal::Status::success(); }
  hal::Status shutdown() override { return hal::Status::success(); }
  hal::ReturnType read(hal::Duration time, hal::Duration) noexcept override {
    state_.position_rad = command_.position_rad;
    state_.stamp = time;
    if (++reads_ >= fail_at_) {
      set_error("node 4 (joint A4): EMCY 0x2310");
      return hal::ReturnType::error;
    }
    return hal::ReturnType::ok;
  }
  hal::ReturnType write(hal::Duration, hal::Duration) noexcept override {
    return reads_ >= fail_at_ ? hal::ReturnType::error : hal::ReturnType::ok;
  }
  bool commands_followed_after_error() const noexcept override {
    return followed_ && reads_ >= fail_at_;
  }

 private:
  int fail_at_;
  bool followed_;
  int reads_ = 0;
};

struct FaultRun {
  double peak_qd = 0.0;      // joint 1 commanded velocity at most
  double worst_dv_dt = 0.0;  // largest change of it per second between cycles
  double qd_at_fault = 0.0;
  bool stopped = false;  // the stop mode was seen
  bool at_rest = false;
  FaultReason fault = FaultReason::none;
};

FaultRun run_fault(bool followed) {
  config::RobotConfig robot;
  robot.model = kinematics::kr210_defaults();
  config::ControllerConfig cfg;
  cfg.backend = "faulting";
  cfg.rate_hz = 1000.0;
  cfg.telemetry.enabled = false;
  FaultingHardware hw(600, followed);
  Controller controller(robot, cfg, hw);
  controller.configure();
  controller.activate();
  JointVector goal = JointVector::Zero();
  goal[0] = 1.5;
  JointState start;
  Trajectory move;
  EXPECT_EQ(plan_ptp(robot.model.limits, start, goal, 1.0, move), PlanStatus::ok);
  EXPECT_TRUE(controller.submit(move).ok());
  FaultRun r;
  double previous = 0.0;
  for (int i = 0; i < 3000; ++i) {
    EXPECT_TRUE(controller.step());
    const ControllerStatus s = controller.status();
    const double qd = s.qd_cmd[0];
    r.peak_qd = std::max(r.peak_qd, std::abs(qd));
    r.worst_dv_dt = std::max(r.worst_dv_dt, std::abs(qd - previous) * cfg.rate_hz);
    if (s.fault.latched() && r.fault == FaultReason::none) {
      r.fault = s.fault.reason;
      r.qd_at_fault = std::abs(previous);
    }
    r.stopped = r.stopped || s.motion == MotionMode::stopping;
    previous = qd;
  }
  const ControllerStatus s = controller.status();
  r.at_rest = s.at_rest() && s.qd_cmd.isZero(0.0);
  return r;
}

}  // namespace backend_fault_stop_test
using namespace backend_fault_stop_test;

TEST(BackendFaultStop, OneDrivesFaultBringsTheOthersToRestOnTheJerkLimitedStop) {
  const FaultRun r = run_fault(true);
  const double a_max = kinematics::kr210_defaults().limits.acceleration_rad_s2[0];
  EXPECT_EQ(r.fault, FaultReason::backend_read_error);
  EXPECT_GT(r.qd_at_fault, 0.5) << "the fault must hit the move at speed";
  EXPECT_TRUE(r.stopped);
  EXPECT_TRUE(r.at_rest);
  EXPECT_LE(r.worst_dv_dt, 1.05 * a_max) << "a step in commanded velocity";
  std::printf("[measure] one drive's fault at %.3f rad/s: worst dv/dt %.2f rad/s^2 (limit %.1f)\n",
              r.qd_at_fault, r.worst_dv_dt, a_max);
}

TEST(BackendFaultStop, ABackendThatCannotCarryTheStopIsHeld) {
  const FaultRun r = run_fault(false);
  const double a_max = kinematics::kr210_defaults().limits.acceleration_rad_s2[0];
  EXPECT_EQ(r.fault, FaultReason::backend_read_error);
  EXPECT_FALSE(r.stopped);
  EXPECT_GT(r.worst_dv_dt, 10.0 * a_max) << "held: the command freezes at once";
}

}  // namespace
}  // namespace kr210::control
