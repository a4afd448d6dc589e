#include "kr210/control/pick_place.hpp"
#include "kr210/control/rt_setup.hpp"

#include "kr210/kinematics/kinematics.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <stdexcept>
#include <thread>

namespace kr210::control {
namespace {

template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), fmt, args...);
  return buffer;
}

std::string xyz(const Eigen::Vector3d& p) {
  return format("(%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
}

/// Per-cycle observer on the control thread: following error against the previous command and
/// the object's ground-truth position, published through relaxed atomics.
class TaskWatch final : public CycleHook {
 public:
  TaskWatch(const hal::HardwareInterface& hardware, CycleHook* extra)
      : hardware_(hardware), extra_(extra) {}

  void on_cycle(double t_s, const hal::JointState& measured,
                JointState& setpoint) noexcept override {
    if (have_previous_) {
      const double error = (measured.position_rad - previous_q_).cwiseAbs().maxCoeff();
      if (std::isfinite(error) && error > max_error_.load(std::memory_order_relaxed)) {
        max_error_.store(error, std::memory_order_relaxed);
      }
    }
    previous_q_ = setpoint.q;
    have_previous_ = true;
    Eigen::Isometry3d pose;
    if (hardware_.object_pose(pose)) {
      x_.store(pose.translation().x(), std::memory_order_relaxed);
      y_.store(pose.translation().y(), std::memory_order_relaxed);
      z_.store(pose.translation().z(), std::memory_order_relaxed);
      has_object_.store(true, std::memory_order_relaxed);
      ever_seen_.store(true, std::memory_order_relaxed);
    } else {
      has_object_.store(false, std::memory_order_relaxed);
    }
    if (extra_ != nullptr) {
      extra_->on_cycle(t_s, measured, setpoint);
    }
  }

  [[nodiscard]] double max_error() const noexcept {
    return max_error_.load(std::memory_order_relaxed);
  }
  /// The backend reported the object at least once (it has ground truth).
  [[nodiscard]] bool ever_seen() const noexcept {
    return ever_seen_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::optional<Eigen::Vector3d> object() const noexcept {
    if (!has_object_.load(std::memory_order_relaxed)) {
      return std::nullopt;
    }
    return Eigen::Vector3d(x_.load(std::memory_order_relaxed), y_.load(std::memory_order_relaxed),
                           z_.load(std::memory_order_relaxed));
  }

 private:
  const hal::HardwareInterface& hardware_;
  CycleHook* extra_;
  JointVector previous_q_ = JointVector::Zero();
  bool have_previous_ = false;
  std::atomic<double> max_error_{0.0};
  std::atomic<double> x_{0.0};
  std::atomic<double> y_{0.0};
  std::atomic<double> z_{0.0};
  std::atomic<bool> has_object_{false};
  std::atomic<bool> ever_seen_{false};
};

std::string failure_reason(RunnerFailure failure, Phase phase) {
  const std::string where = phase_name(phase);
  switch (failure) {
    case RunnerFailure::grasp_missed:
      return "grasp failed: the gripper closed on nothing (" + where + ")";
    case RunnerFailure::object_lost:
      return "object slipped out of the gripper during " + where;
    case RunnerFailure::gripper_timeout:
      return "the gripper did not finish in time (" + where + ")";
    case RunnerFailure::not_planned:
      return "internal: the sequence was not planned";
    case RunnerFailure::none:
      break;
  }
  return "the sequence failed during " + where;
}

}  // namespace

bool inside_bin(const config::BinConfig& bin, const Eigen::Vector3d& position_m) {
  const double r = (position_m.head<2>() - bin.center_xy_m).norm();
  return r < bin.inner_radius_m && position_m.z() > bin.bottom_z_m + bin.floor_thickness_m &&
         position_m.z() < bin.bottom_z_m + bin.height_m;
}

PickPlaceResult run_pick_place(const config::RobotConfig& robot,
                               const config::ControllerConfig& controller_config,
                               const config::SceneConfig& scene, hal::HardwareInterface& hardware,
                               const Eigen::Vector3d& target_m, const PickPlaceOptions& options) {
  PickPlaceResult result;
  result.target_m = target_m;
  auto say = [&](const std::string& line) {
    if (options.progress) {
      options.progress(line);
    }
  };

  TaskWatch watch(hardware, options.extra_hook);
  Controller controller(robot, controller_config, hardware);
  controller.set_cycle_hook(&watch);
  controller.configure();
  controller.activate();
  const double period = controller.period_s();

  const ControllerStatus start = controller.status();
  const PickPlacePlan plan = plan_pick_place(robot, scene, target_m, start.q_cmd,
                                             options.speed_fraction, period, options.search);
  result.planning_time_s = plan.planning_time_s;
  if (!plan.ok) {
    result.refused = true;
    result.failed_phase = plan.failed_phase;
    result.reason = "refused before motion: " + plan.reason;
    say(result.reason);
    controller.shutdown();
    result.telemetry_error = controller.telemetry_error();
    result.object_final_m = watch.object();
    return result;
  }
  result.via_used = plan.via_used;
  result.approach = plan.approach;
  say(
      format("planned in %.0f ms: %.2f s of motion (plus gripper time) at %.0f %% speed, "
             "approach yaw %.0f deg, back-off %.2f m, grasp %.2f m back and %.2f m up, %d/%d/%d "
             "waypoints to the pre-grasp/bin/home, drive torque at most %.0f %% of its limit",
             1e3 * plan.planning_time_s, plan.sequence.motion_duration_s(),
             100.0 * plan.speed_fraction, kinematics::rad_to_deg(plan.approach.yaw_rad),
             plan.approach.backoff_m, plan.approach.depth_m, plan.approach.height_m,
             plan.waypoints[0], plan.waypoints[1], plan.waypoints[2], 100.0 * plan.torque_ratio));
  if (plan.via_used) {
    say("  to the bin around the scene: " + plan.direct_refusal);
  }
  const SubmitResult submitted = controller.submit(plan.sequence);
  if (!submitted.ok()) {
    controller.shutdown();
    throw std::runtime_error(std::string("the controller refused the sequence: ") +
                             (submitted.error != nullptr ? submitted.error : "unknown"));
  }

  double started_s = -1.0;
  double ended_s = -1.0;
  bool finished = false;
  bool failed = false;
  Phase running = Phase::idle;  // the task phase in progress (not done / failed / stopping)
  auto drain = [&] {
    Event event;
    while (controller.poll_event(event)) {
      switch (event.kind) {
        case EventKind::phase_changed:
          if (event.phase != Phase::failed && event.phase != Phase::stopping &&
              event.phase != Phase::done && event.phase != Phase::idle) {
            running = event.phase;
          }
          if (event.previous_phase != Phase::idle) {
            result.phases.push_back({event.previous_phase, event.duration_s});
            say(format("  %-12s %6.3f s", phase_name(event.previous_phase), event.duration_s));
          }
          break;
        case EventKind::motion_accepted:
          started_s = event.t_s;
          break;
        case EventKind::sequence_done:
          ended_s = event.t_s;
          finished = true;
          result.sequence_done = true;
          break;
        case EventKind::sequence_failed:
          ended_s = event.t_s;
          finished = true;
          failed = true;
          result.failed_phase = running;
          result.reason = failure_reason(event.failure, running);
          break;
        case EventKind::motion_rejected:
        case EventKind::fault_latched:
          if (!failed) {
            ended_s = event.t_s;
            failed = true;
            finished = true;
            result.failed_phase = running;
            result.reason = std::string(to_string(event.kind)) + ": " + event.message.data();
          }
          break;
        default:
          break;
      }
    }
  };

  // The allowance is for 100 % speed: a run at 10 % takes ten times as long to end.
  const double timeout_s = options.timeout_s / std::clamp(options.speed_fraction, 1e-3, 1.0);
  const auto timeout_cycles = static_cast<std::uint64_t>(timeout_s / period);
  if (options.realtime) {
    controller.start_realtime();
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!finished && std::chrono::steady_clock::now() < deadline &&
           stop_signal_received() == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      drain();
    }
  } else {
    std::uint64_t cycles = 0;
    while (!finished && cycles < timeout_cycles && stop_signal_received() == 0) {
      if (!controller.step()) {
        break;
      }
      ++cycles;
      drain();
    }
  }
  const int signal = stop_signal_received();
  if (!finished && signal != 0) {
    // SIGINT/SIGTERM/SIGHUP (kr210/control/fail_safe.hpp): controller.shutdown() below makes the
    // controlled stop; the job is not done.
    failed = true;
    result.reason = format("stopped by signal %d (%s) before the sequence ended", signal,
                           signal == SIGINT    ? "SIGINT"
                           : signal == SIGTERM ? "SIGTERM"
                                               : "other");
    result.failed_phase = controller.status().phase;
  } else if (!finished) {
    failed = true;
    result.reason = format("the sequence did not end within %.0f s (%.0f s at %.0f %% speed)",
                           timeout_s, options.timeout_s, 100.0 * options.speed_fraction);
    result.failed_phase = controller.status().phase;
  }
  if (started_s >= 0.0 && ended_s >= started_s) {
    result.cycle_time_s = ended_s - started_s;
  }

  // Let the object come to rest, then judge it by the backend's ground truth: at rest = moved
  // less than 2 mm over one settle time. A cylinder that lands on its side in the bin may roll
  // for a while; it gets up to kSettleWindows settle times to stop (the arm is home by then).
  constexpr int kSettleWindows = 4;
  std::optional<Eigen::Vector3d> before = watch.object();
  std::optional<Eigen::Vector3d> after = before;
  for (int window = 0; window < kSettleWindows && signal == 0 && (window == 0 || !failed);
       ++window) {
    before = watch.object();
    if (options.realtime) {
      std::this_thread::sleep_for(std::chrono::duration<double>(scene.task.settle_time_s));
    } else {
      const auto settle = static_cast<int>(scene.task.settle_time_s / period);
      for (int i = 0; i < settle && controller.step(); ++i) {
      }
    }
    drain();
    after = watch.object();
    const bool moving = before && after && (*after - *before).norm() >= 0.002;
    if (!moving || !after || !inside_bin(scene.bin, *after)) {
      break;
    }
  }
  // shutdown() runs the cycles of the controlled stop (each with its telemetry row): count them.
  controller.shutdown();
  const StatsReport stats = controller.statistics();
  result.overruns = stats.overruns;
  result.cycles = stats.cycles;
  result.max_following_error_rad = watch.max_error();
  result.telemetry_error = controller.telemetry_error();
  if (!result.telemetry_error.empty()) {
    failed = true;  // the run's record is lost: not a success, whatever the arm did
    result.reason = result.telemetry_error;
  }

  Eigen::Isometry3d pose;
  result.placement_measured = hardware.object_pose(pose) || watch.ever_seen();
  result.object_final_m = after;
  if (!result.placement_measured) {
    result.placed = false;
    if (!failed) {
      result.reason = "not measured: the backend has no ground truth of the object";
    }
  } else if (!failed) {
    const bool at_rest = before && after && (*after - *before).norm() < 0.002;
    const bool in_bin = after && inside_bin(scene.bin, *after);
    result.placed = at_rest && in_bin;
    if (!result.placed) {
      result.reason = after ? (in_bin ? "the object is still moving in the bin at "
                                      : "the object is not in the bin: it ended at ") +
                                  xyz(*after)
                            : "the object is gone";
    }
  }
  say(result.placed ? "placed: the cylinder is at rest in the bin at " + xyz(*after)
                    : "not placed: " + result.reason);
  return result;
}

}  // namespace kr210::control
