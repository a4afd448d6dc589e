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

Pose translation_pose(const Eigen::Vector3d& p) {
  Pose pose = Pose::Identity();
  pose.translation() = p;
  return pose;
}

template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), fmt, args...);
  return buffer;
}

std::string xyz(const Eigen::Vector3d& p) {
  return format("(%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
}

/// A box with any orientation: centre, rotation (columns = box axes), half sizes.
struct OrientedBox {
  Eigen::Vector3d center;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d half;
};

// Separating-axis test of an oriented box against an axis-aligned one grown by `margin`
// (Ericson, Real-Time Collision Detection, 4.4.1, with the AABB as box A).
bool overlaps(const OrientedBox& b, const config::AlignedBox& box, double margin) {
  const Eigen::Vector3d a = 0.5 * box.size_m + Eigen::Vector3d::Constant(margin);
  const Eigen::Vector3d t = b.center - box.center_m;
  const Eigen::Matrix3d& r = b.rotation;  // r(i, j) = A_i . B_j with A the world axes
  const Eigen::Matrix3d abs_r = r.cwiseAbs().array() + 1e-12;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(t[i]) > a[i] + b.half.dot(abs_r.row(i))) {
      return false;
    }
  }
  for (int j = 0; j < 3; ++j) {
    if (std::abs(t.dot(r.col(j))) > a.dot(abs_r.col(j)) + b.half[j]) {
      return false;
    }
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3;
    const int i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3;
      const int j2 = (j + 2) % 3;
      const double ra = a[i1] * abs_r(i2, j) + a[i2] * abs_r(i1, j);
      const double rb = b.half[j1] * abs_r(i, j2) + b.half[j2] * abs_r(i, j1);
      if (std::abs(t[i2] * r(i1, j) - t[i1] * r(i2, j)) > ra + rb) {
        return false;
      }
    }
  }
  return true;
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

PickPlacePoses pick_place_poses(const config::SceneConfig& scene, const Eigen::Vector3d& target_m) {
  const auto& task = scene.task;
  PickPlacePoses poses;
  const Eigen::Vector3d grasp = target_m + task.grasp_offset_m;
  poses.grasp = translation_pose(grasp);
  poses.pregrasp = translation_pose(grasp - task.pregrasp_backoff_m * Eigen::Vector3d::UnitX());
  const Eigen::Vector3d lifted = grasp + task.lift_m * Eigen::Vector3d::UnitZ();
  poses.lifted = translation_pose(lifted);
  poses.withdrawn = translation_pose(lifted - task.withdraw_m * Eigen::Vector3d::UnitX());
  poses.bin_via = translation_pose(task.drop_position_m + task.bin_via_offset_m);
  poses.drop = translation_pose(task.drop_position_m);
  poses.retreat =
      translation_pose(task.drop_position_m + task.release_retreat_m * Eigen::Vector3d::UnitZ());
  return poses;
}

ClearanceReport check_shelf_clearance(const config::RobotConfig& robot,
                                      const config::SceneConfig& scene,
                                      const MotionSequence& planned) {
  const auto& gripper = robot.gripper;
  const auto& target = scene.target;
  const auto shelf = scene.shelf.boxes();
  const std::size_t boards = scene.shelf.board_tops_m.size();
  const double open_q = gripper.open_command_m;
  // Closed on the cylinder: inner gap = diameter.
  const double closed_q = 0.5 * (gripper.gap_at_zero_m - 2.0 * target.radius_m);
  // The held cylinder's centre in the gripper frame (grasped at grasp_offset, base orientation).
  const Eigen::Vector3d object_in_gripper = -scene.task.grasp_offset_m;
  const double step_s = scene.task.check_step_s;
  const double margin = scene.task.clearance_m;

  bool holding = false;
  // The cylinder stands on a board when the gripper closes; the first motion after the close
  // (the lift) takes it off its support, so the held cylinder is checked from the next one on.
  bool lifted = false;
  bool lifting = false;
  JointState sample;
  for (int s = 0; s < planned.size(); ++s) {
    const auto& step = planned.step(s);
    if (step.kind == MotionSequence::StepKind::gripper) {
      if (step.gripper == motion::GripperAction::close) {
        holding = true;
        lifted = false;
      } else if (step.gripper == motion::GripperAction::open) {
        holding = false;
      }
      continue;
    }
    if (step.kind == MotionSequence::StepKind::wait) {
      continue;
    }
    lifting = holding && !lifted;
    const double duration = step.trajectory.duration_s();
    const int samples = static_cast<int>(std::ceil(duration / step_s));
    const double finger_q = holding ? closed_q : open_q;
    for (int k = 0; k <= samples; ++k) {
      const double t = std::min(duration, k * step_s);
      step.trajectory.sample(t, sample);
      const Pose g = kinematics::forward(robot.model, sample.q);
      struct Part {
        const char* name;
        Eigen::Vector3d center_in_gripper;
        Eigen::Vector3d size;
      };
      std::array<Part, 4> parts{{
          {"gripper", Eigen::Vector3d::Zero(), gripper.base_box_m},
          {"right finger", gripper.right_finger_origin_m + finger_q * Eigen::Vector3d::UnitY(),
           gripper.finger_box_m},
          {"left finger", gripper.left_finger_origin_m - finger_q * Eigen::Vector3d::UnitY(),
           gripper.finger_box_m},
          {"held cylinder", object_in_gripper,
           Eigen::Vector3d(2 * target.radius_m, 2 * target.radius_m, target.length_m)},
      }};
      const int part_count = holding && !lifting ? 4 : 3;
      for (int p = 0; p < part_count; ++p) {
        const auto& part = parts[static_cast<std::size_t>(p)];
        const OrientedBox box{g * part.center_in_gripper, g.linear(), 0.5 * part.size};
        for (std::size_t o = 0; o < shelf.size(); ++o) {
          if (overlaps(box, shelf[o], margin)) {
            ClearanceReport report;
            report.ok = false;
            report.step = s;
            report.phase = step.phase;
            report.t_s = t;
            report.part = part.name;
            report.obstacle = o < boards ? "board " + std::to_string(o + 1)
                                         : "upright " + std::to_string(o - boards + 1);
            return report;
          }
        }
      }
    }
    if (lifting) {
      lifted = true;
    }
  }
  return {};
}

namespace {

/// Plans one route of the job into plan.sequence and checks it; on failure fills reason and
/// failed_phase. `via` adds the bin via point between the withdrawn pose and the drop.
bool plan_route(const config::RobotConfig& robot, const config::SceneConfig& scene,
                const JointVector& start_q, double speed_fraction, double period_s, bool via,
                PickPlacePlan& plan) {
  const auto& p = plan.poses;
  auto& seq = plan.sequence;
  seq.clear();
  seq.add_gripper(motion::GripperAction::open, Phase::to_pregrasp);
  seq.add_ptp_to_pose(p.pregrasp, Phase::to_pregrasp);
  seq.add_lin(p.grasp, Phase::approach);
  seq.add_gripper(motion::GripperAction::close, Phase::grasp);
  seq.add_lin(p.lifted, Phase::lift);
  seq.add_lin(p.withdrawn, Phase::lift);
  if (via) {
    seq.add_ptp_to_pose(p.bin_via, Phase::to_bin, scene.task.via_blend_s);
  }
  seq.add_ptp_to_pose(p.drop, Phase::to_bin);
  seq.add_gripper(motion::GripperAction::open, Phase::release);
  seq.add_lin(p.retreat, Phase::retreat);
  seq.add_ptp(scene.task.home_joints_rad, Phase::home);

  const SequencePlan planned = seq.plan(robot.model, start_q, speed_fraction, period_s);
  if (!planned.ok()) {
    plan.failed_phase = planned.phase;
    plan.reason = std::string("cannot plan ") + phase_name(planned.phase) + " (" +
                  to_string(planned.status) + ")" +
                  (planned.reason.empty() ? "" : ": " + planned.reason);
    return false;
  }
  const ClearanceReport clearance = check_shelf_clearance(robot, scene, seq);
  if (!clearance.ok) {
    plan.failed_phase = clearance.phase;
    char buffer[256];
    std::snprintf(buffer, sizeof(buffer),
                  "path too close to the shelf: the %s comes within %.3f m of %s during %s "
                  "(%.2f s into the step)",
                  clearance.part.c_str(), scene.task.clearance_m, clearance.obstacle.c_str(),
                  phase_name(clearance.phase), clearance.t_s);
    plan.reason = buffer;
    return false;
  }
  return true;
}

}  // namespace

PickPlacePlan plan_pick_place(const config::RobotConfig& robot, const config::SceneConfig& scene,
                              const Eigen::Vector3d& target_m, const JointVector& start_q,
                              double speed_fraction, double period_s) {
  PickPlacePlan plan;
  plan.target_m = target_m;
  plan.poses = pick_place_poses(scene, target_m);
  // The direct joint move from the withdrawn pose to the drop is the shorter cycle; where it
  // sweeps the gripper or the held cylinder into the shelf, the route through the via point
  // (pulled in, clear of the shelf) is taken instead. A failure before to_bin fails both
  // routes the same way, so only to_bin failures are retried.
  plan.via_used = false;
  if (plan_route(robot, scene, start_q, speed_fraction, period_s, false, plan)) {
    plan.ok = true;
    return plan;
  }
  if (plan.failed_phase != Phase::to_bin) {
    return plan;
  }
  const std::string direct_reason = plan.reason;
  plan.reason.clear();
  plan.failed_phase = Phase::idle;
  plan.via_used = true;
  if (plan_route(robot, scene, start_q, speed_fraction, period_s, true, plan)) {
    plan.ok = true;
    plan.direct_refusal = direct_reason;
    return plan;
  }
  plan.reason += " (the direct route: " + direct_reason + ")";
  return plan;
}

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
  const PickPlacePlan plan =
      plan_pick_place(robot, scene, target_m, start.q_cmd, options.speed_fraction, period);
  if (!plan.ok) {
    result.refused = true;
    result.failed_phase = plan.failed_phase;
    result.reason = "refused before motion: " + plan.reason;
    say(result.reason);
    controller.shutdown();
    result.object_final_m = watch.object();
    return result;
  }
  result.via_used = plan.via_used;
  say(format("planned: %.2f s of motion (plus gripper time) at %.0f %% speed, %s",
             plan.sequence.motion_duration_s(), 100.0 * options.speed_fraction,
             plan.via_used ? "to the bin through the via point (the direct route is not clear)"
                           : "straight to the bin"));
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

  const auto timeout_cycles = static_cast<std::uint64_t>(options.timeout_s / period);
  if (options.realtime) {
    controller.start_realtime();
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(options.timeout_s);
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
    // SIGINT/SIGTERM (tools/kr210ctl/fail_safe.hpp): controller.shutdown() below makes the
    // controlled stop; the job is not done.
    failed = true;
    result.reason = format("stopped by signal %d (%s) before the sequence ended", signal,
                           signal == SIGINT    ? "SIGINT"
                           : signal == SIGTERM ? "SIGTERM"
                                               : "other");
    result.failed_phase = controller.status().phase;
  } else if (!finished) {
    failed = true;
    result.reason = format("the sequence did not end within %.0f s", options.timeout_s);
    result.failed_phase = controller.status().phase;
  }
  if (started_s >= 0.0 && ended_s >= started_s) {
    result.cycle_time_s = ended_s - started_s;
  }

  // Let the object come to rest, then judge it by the backend's ground truth.
  const std::optional<Eigen::Vector3d> before = watch.object();
  if (signal != 0) {
    // Stopping: no settling.
  } else if (options.realtime) {
    std::this_thread::sleep_for(std::chrono::duration<double>(scene.task.settle_time_s));
  } else {
    const auto settle = static_cast<int>(scene.task.settle_time_s / period);
    for (int i = 0; i < settle && controller.step(); ++i) {
    }
  }
  drain();
  const std::optional<Eigen::Vector3d> after = watch.object();
  const StatsReport stats = controller.statistics();
  result.overruns = stats.overruns;
  result.cycles = stats.cycles;
  result.max_following_error_rad = watch.max_error();
  controller.shutdown();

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
