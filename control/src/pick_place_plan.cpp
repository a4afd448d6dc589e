// Planning the pick-and-place before any motion: approach search, joint paths around the scene
// (kr210::planning), straight lines checked along their whole path, one full check at the end.
#include "kr210/control/pick_place.hpp"
#include "kr210/control/scene_check.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/planning/planning.hpp"

#include "joint_torque.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace kr210::control {
namespace {

/// The grasp-point variants of the search [m]: the fingers' pads are 0.15 m long, centred on the
/// cylinder's axis by default; with the axis 0.015 m beyond their centre the simulated grip still
/// settles as quickly (0.03 m: the squeezed cylinder chatters and the close may not finish within
/// task.grasp_timeout). The fingers are 0.05 m tall on a 0.25 m cylinder, so the grasp may move
/// 0.05 m up or down its axis and stay 0.05 m inside its ends.
constexpr double kGraspDepthStepM = 0.015;
constexpr double kGraspHeightStepM = 0.05;

/// Share of a drive's torque limit a planned motion may ask for: the rest is the drive's
/// headroom to correct its tracking error (a drive at its limit lags, and the following-error
/// check trips at 0.05 rad). Measured: a to_bin that asked 1.23 of joint 2's limit tripped it;
/// spawn location 9 asks 0.90 at full speed and tracks within 0.003 rad.
constexpr double kTorqueBudget = 0.95;
/// Where a sequence asks for more, it is planned again slower (the same paths, time-scaled: the
/// inertial torques fall with the square of the speed), at the speed the samples' torques allow
/// or at most kTorqueSlowdown of the last, kTorqueRetries times, down to kTorqueMinSpeed of the
/// asked speed. The torque is sampled every kTorqueStepS (jerk-limited motion: it changes
/// smoothly; the budget's margin covers what lies between samples).
constexpr double kTorqueSlowdown = 0.95;
constexpr int kTorqueRetries = 3;
constexpr double kTorqueMinSpeed = 0.4;
constexpr double kTorqueStepS = 0.02;

template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer), fmt, args...);
  return buffer;
}

Pose make_pose(const Eigen::Matrix3d& r, const Eigen::Vector3d& p) {
  Pose pose = Pose::Identity();
  pose.linear() = r;
  pose.translation() = p;
  return pose;
}

/// What the gripper carries in each part of the job: open, closed on the cylinder that still
/// stands on the board (not checked), closed carrying it.
using Carries = SequenceCarries;

Carries carries_for(const config::RobotConfig& robot, const config::SceneConfig& scene,
                    const PickPlacePoses& poses, const Eigen::Vector3d& target_m) {
  Carries c;
  c.open.finger_q_m = robot.gripper.open_command_m;
  // Closed on the cylinder: inner gap = diameter.
  c.lifting.finger_q_m = 0.5 * (robot.gripper.gap_at_zero_m - 2.0 * scene.target.radius_m);
  c.holding = c.lifting;
  c.holding.holding = true;
  c.holding.object_in_gripper =
      poses.grasp.inverse() * make_pose(Eigen::Matrix3d::Identity(), target_m);
  return c;
}

/// The pick-and-place's refusal of a path: the scene check's, in the phase it was planned for.
std::string too_close(PathContact hit, Phase phase) {
  hit.phase = phase;
  hit.step = 0;  // "into the step"
  return hit.describe();
}

/// Every sampled step of a planned sequence against the scene, with what the gripper carries.
ClearanceReport check_sequence(SceneCheck& check, const Carries& carries,
                               const MotionSequence& planned) {
  ClearanceReport report;
  if (const auto hit = check.check_sequence(planned, carries)) {
    report.ok = false;
    report.step = hit->step;
    report.phase = hit->phase;
    report.t_s = hit->t_s;
    report.part = hit->contact.part;
    report.obstacle = hit->contact.obstacle;
    report.refusal = too_close(*hit, hit->phase);
  }
  return report;
}

/// The search's stages in the order a candidate passes them; a refusal reports the candidate
/// that got furthest.
enum class Stage : std::uint8_t {
  pregrasp_ik,
  approach,
  lift,
  to_pregrasp,
  drop_ik,
  to_bin,
  retreat,
  home,
  sequence,
  done
};

struct Failure {
  Stage stage = Stage::pregrasp_ik;
  Phase phase = Phase::to_pregrasp;
  std::string reason;
};

/// One planned joint move: the waypoints after the start.
struct JointRoute {
  std::vector<JointVector> waypoints;  ///< the last is the target
  bool direct = false;
};

class Search {
 public:
  Search(const config::RobotConfig& robot, const config::SceneConfig& scene,
         const Eigen::Vector3d& target_m, const JointVector& start_q, double speed_fraction,
         double period_s, const PickPlaceSearch& options)
      : robot_(robot),
        scene_(scene),
        target_(target_m),
        start_q_(start_q),
        speed_(speed_fraction),
        period_(period_s),
        options_(options),
        check_(robot, scene),
        torques_(robot),
        ik_(robot.model) {
    // The drives' torque limits: the robot description's effort limits as the simulator scales
    // them (simulation.effort_scale), the torque it gives its joint motors.
    for (int j = 0; j < kinematics::kNumJoints; ++j) {
      torque_limit_nm_[j] =
          robot.urdf_joints[static_cast<std::size_t>(j)].effort_limit * scene.physics.effort_scale;
    }
  }

  PickPlacePlan run();

 private:
  std::vector<Approach> approaches() const;
  /// In-limit IK solutions of `pose`, nearest `seed` first, at most max_ik_branches.
  std::vector<JointVector> branches(const Pose& pose, const JointVector& seed) const;
  /// A joint route from a to b clear for `carry`; on failure fills `why`.
  bool route(const JointVector& a, const JointVector& b, const Carry& carry, JointRoute& out,
             std::string& why);
  /// The configured via point (task.bin_via_offset) as the one waypoint from a to b, when the
  /// direct line is not clear and both lines through the via are: the hand-made route, quicker
  /// than most planned ones.
  bool via_route(const JointVector& a, const JointVector& b, const Pose& via, JointRoute& out);
  /// A LIN from q to pose, checked; on success q is its end.
  bool line(JointVector& q, const Pose& pose, Phase phase, const Carry& carry, std::string& why);
  void note(Stage stage, Phase phase, std::string reason);
  /// Plans the built sequence from the start, slowing the joints whose drives it would ask for
  /// more than kTorqueBudget of their torque; on failure notes why and returns false.
  bool plan_within_torque(PickPlacePlan& plan);
  bool try_branch(const PickPlacePoses& poses, const JointVector& q_pre, PickPlacePlan& plan);
  void build(const PickPlacePoses& poses, const std::array<JointRoute, 3>& routes, double blend,
             MotionSequence& seq) const;

  const config::RobotConfig& robot_;
  const config::SceneConfig& scene_;
  Eigen::Vector3d target_;
  JointVector start_q_;
  double speed_;
  double period_;
  PickPlaceSearch options_;
  SceneCheck check_;
  detail::JointTorques torques_;
  JointVector torque_limit_nm_;
  kinematics::InverseKinematics ik_;
  Failure furthest_;
  bool any_failure_ = false;
  int drop_branches_tried_ = 0;
  Carries carries_;
  Approach current_;
};

std::vector<Approach> Search::approaches() const {
  const double backoff = scene_.task.pregrasp_backoff_m;
  // Yawed towards the robot first: the wrist then bends less and the reach is shorter.
  const double toward = target_.y() >= 0.0 ? 1.0 : -1.0;
  const double d15 = kinematics::deg_to_rad(15.0);
  const double d30 = kinematics::deg_to_rad(30.0);
  const double short_backoff = std::min(backoff, 0.3);
  std::vector<Approach> list;
  auto add = [&](double yaw, double b, double depth, double height) {
    const bool seen = std::any_of(list.begin(), list.end(), [&](const Approach& a) {
      return a.yaw_rad == yaw && a.backoff_m == b && a.depth_m == depth && a.height_m == height;
    });
    if (!seen) {
      list.push_back({yaw, b, depth, height});
    }
  };
  // The default grasp, yawed, then with a shorter back-off (a pre-grasp that clashes).
  for (const double yaw : {0.0, toward * d15, -toward * d15, toward * d30, -toward * d30}) {
    add(yaw, backoff, 0.0, 0.0);
  }
  for (const double yaw : {0.0, toward * d15, -toward * d15}) {
    add(yaw, short_backoff, 0.0, 0.0);
  }
  // Other grasp points on the cylinder, for deep and far targets: with the grasp at mid height
  // the link_5 box hangs 0.12 m below the wrist axis, 2-5 mm above the board, so it may not
  // enter the bay's front; a grasp further back keeps it in front of the shelf and shortens the
  // reach (the top board's far corners are at its limit), one higher lifts it over the board,
  // one lower shortens the reach to the top board.
  for (const double yaw : {0.0, toward * d15, -toward * d15}) {
    add(yaw, backoff, kGraspDepthStepM, 0.0);
  }
  for (const double yaw : {0.0, toward * d15, -toward * d15}) {
    add(yaw, backoff, 0.0, kGraspHeightStepM);
  }
  for (const double yaw : {0.0, toward * d15, -toward * d15}) {
    add(yaw, backoff, kGraspDepthStepM, -kGraspHeightStepM);
  }
  return list;
}

std::vector<JointVector> Search::branches(const Pose& pose, const JointVector& seed) const {
  kinematics::IkResult ik;
  std::vector<JointVector> out;
  if (ik_.solve(pose, seed, ik) != kinematics::IkStatus::ok) {
    return out;
  }
  const JointVector& w = robot_.model.selection_weights;
  std::vector<std::pair<double, JointVector>> found;
  for (int i = 0; i < ik.count; ++i) {
    const auto& s = ik.solutions[static_cast<std::size_t>(i)];
    if (s.within_limits) {
      found.emplace_back((s.q - seed).cwiseAbs().cwiseProduct(w).sum(), s.q);
    }
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& f : found) {
    if (static_cast<int>(out.size()) >= options_.max_ik_branches) {
      break;
    }
    out.push_back(f.second);
  }
  return out;
}

bool Search::route(const JointVector& a, const JointVector& b, const Carry& carry, JointRoute& out,
                   std::string& why) {
  planning::PlannerOptions po;
  po.seed = options_.seed;
  po.max_iterations = options_.max_iterations;
  po.edge_step_rad = options_.edge_step_rad;
  // Joints 4 and 6 span +-350 deg: search within half a turn beyond the two ends.
  po.lower_rad = robot_.model.limits.lower_rad;
  po.upper_rad = robot_.model.limits.upper_rad;
  for (const int j : {3, 5}) {
    po.lower_rad[j] = std::min(a[j], b[j]) - kinematics::kPi;
    po.upper_rad[j] = std::max(a[j], b[j]) + kinematics::kPi;
  }
  planning::JointPlanner planner(robot_.model.limits, po);
  const double clearance = scene_.task.clearance_m;
  const planning::JointPath path =
      planner.plan(a, b, [&](const JointVector& q) { return check_.is_free(q, carry, clearance); });
  if (!path.ok()) {
    if (path.status == planning::PathStatus::goal_invalid) {
      const auto c = check_.check(b, carry, clearance);
      why = c ? "the " + c->part + " is within " + format("%.3f", clearance) + " m of " +
                    c->obstacle + " there"
              : "the target configuration is not clear";
    } else if (path.status == planning::PathStatus::start_invalid) {
      why = "the start configuration is not clear";
    } else if (path.status == planning::PathStatus::not_found) {
      why = format("no collision-free path within %d iterations", options_.max_iterations);
    } else {
      why = "invalid input";
    }
    return false;
  }
  out.direct = path.direct;
  out.waypoints.assign(path.waypoints.begin() + 1, path.waypoints.end());
  return true;
}

bool Search::via_route(const JointVector& a, const JointVector& b, const Pose& via,
                       JointRoute& out) {
  planning::PlannerOptions po;
  po.edge_step_rad = options_.edge_step_rad;
  const planning::JointPlanner lines(robot_.model.limits, po);
  const double clearance = scene_.task.clearance_m;
  const auto free = [&](const JointVector& q) {
    return check_.is_free(q, carries_.holding, clearance);
  };
  if (lines.line_free(a, b, free)) {
    return false;  // the direct move is clear: route() takes it
  }
  for (const JointVector& q_via : branches(via, a)) {
    if (lines.line_free(a, q_via, free) && lines.line_free(q_via, b, free)) {
      out.direct = false;
      out.waypoints = {q_via, b};
      return true;
    }
  }
  return false;
}

bool Search::line(JointVector& q, const Pose& pose, Phase phase, const Carry& carry,
                  std::string& why) {
  LinPlan lin = plan_lin(robot_.model, q, pose, speed_, period_);
  if (lin.status != PlanStatus::ok) {
    why = std::string("cannot plan ") + phase_name(phase) + " (" + to_string(lin.status) +
          "): LIN refused: " + lin.reason;
    return false;
  }
  if (const auto hit = check_.check_path(lin.trajectory, carry)) {
    why = too_close(*hit, phase);
    return false;
  }
  q = lin.trajectory.end_state().q;
  return true;
}

void Search::note(Stage stage, Phase phase, std::string reason) {
  if (!any_failure_ || stage > furthest_.stage) {
    furthest_ = {stage, phase, std::move(reason)};
    any_failure_ = true;
  }
}

bool Search::plan_within_torque(PickPlacePlan& plan) {
  double speed = speed_;
  for (int attempt = 0;; ++attempt) {
    const SequencePlan planned = plan.sequence.plan(robot_.model, start_q_, speed, period_);
    if (!planned.ok()) {
      note(Stage::sequence, planned.phase,
           std::string("cannot plan ") + phase_name(planned.phase) + " (" +
               to_string(planned.status) + ")" +
               (planned.reason.empty() ? "" : ": " + planned.reason));
      return false;
    }
    detail::TorquePeak worst;
    Phase worst_phase = Phase::idle;
    for (int s = 0; s < plan.sequence.size(); ++s) {
      const auto& step = plan.sequence.step(s);
      if (step.kind == MotionSequence::StepKind::gripper ||
          step.kind == MotionSequence::StepKind::wait) {
        continue;
      }
      const detail::TorquePeak peak = detail::torque_peak(
          torques_, step.trajectory, torque_limit_nm_, kTorqueBudget, kTorqueStepS);
      worst.max_speed_scale = std::min(worst.max_speed_scale, peak.max_speed_scale);
      if (peak.ratio > worst.ratio) {
        const double scale = worst.max_speed_scale;
        worst = peak;
        worst.max_speed_scale = scale;
        worst_phase = step.phase;
      }
    }
    if (worst.ratio <= kTorqueBudget) {
      plan.torque_ratio = worst.ratio;
      plan.speed_fraction = speed;
      return true;
    }
    const double next = speed * std::min(kTorqueSlowdown, 0.98 * worst.max_speed_scale);
    if (attempt == kTorqueRetries || next < kTorqueMinSpeed * speed_) {
      note(Stage::sequence, worst_phase,
           format("cannot plan %s within the drives' torque: joint %d needs %.0f N m, more than "
                  "%.0f %% of its %.0f N m limit, %.2f s into the step at %.0f %% of the asked "
                  "speed%s",
                  phase_name(worst_phase), worst.joint + 1, std::abs(worst.torque_nm),
                  100.0 * kTorqueBudget, torque_limit_nm_[worst.joint], worst.t_s,
                  100.0 * speed / speed_,
                  worst.max_speed_scale <= 0.0 ? " (gravity alone asks for more)" : ""));
      return false;
    }
    // The same paths, slower: velocity by s, acceleration by s^2 (the inertial torque with it).
    speed = next;
  }
}

void Search::build(const PickPlacePoses& poses, const std::array<JointRoute, 3>& routes,
                   double blend, MotionSequence& seq) const {
  auto add_route = [&](const JointRoute& r, Phase phase) {
    for (std::size_t i = 0; i < r.waypoints.size(); ++i) {
      const bool last = i + 1 == r.waypoints.size();
      seq.add_ptp(r.waypoints[i], phase, last ? 0.0 : blend);
    }
  };
  seq.clear();
  seq.add_gripper(motion::GripperAction::open, Phase::to_pregrasp);
  add_route(routes[0], Phase::to_pregrasp);
  seq.add_lin(poses.grasp, Phase::approach);
  seq.add_gripper(motion::GripperAction::close, Phase::grasp);
  seq.add_lin(poses.lifted, Phase::lift);
  seq.add_lin(poses.withdrawn, Phase::lift);
  add_route(routes[1], Phase::to_bin);
  seq.add_gripper(motion::GripperAction::open, Phase::release);
  seq.add_lin(poses.retreat, Phase::retreat);
  add_route(routes[2], Phase::home);
}

bool Search::try_branch(const PickPlacePoses& poses, const JointVector& q_pre,
                        PickPlacePlan& plan) {
  std::string why;
  JointVector q = q_pre;
  if (!line(q, poses.grasp, Phase::approach, carries_.open, why)) {
    note(Stage::approach, Phase::approach, why);
    return false;
  }
  if (!line(q, poses.lifted, Phase::lift, carries_.lifting, why) ||
      !line(q, poses.withdrawn, Phase::lift, carries_.holding, why)) {
    note(Stage::lift, Phase::lift, why);
    return false;
  }
  const JointVector q_withdrawn = q;
  std::array<JointRoute, 3> routes;
  if (!route(start_q_, q_pre, carries_.open, routes[0], why)) {
    note(Stage::to_pregrasp, Phase::to_pregrasp, "to the pre-grasp: " + why);
    return false;
  }
  const auto drops = branches(poses.drop, q_withdrawn);
  if (drops.empty()) {
    note(Stage::drop_ik, Phase::to_bin,
         format("cannot plan to_bin: the drop pose (%.3f, %.3f, %.3f) m has no IK solution within "
                "the joint limits",
                poses.drop.translation().x(), poses.drop.translation().y(),
                poses.drop.translation().z()));
    return false;
  }
  for (const JointVector& q_drop : drops) {
    ++drop_branches_tried_;
    if (!via_route(q_withdrawn, q_drop, poses.bin_via, routes[1]) &&
        !route(q_withdrawn, q_drop, carries_.holding, routes[1], why)) {
      note(Stage::to_bin, Phase::to_bin, "to the bin: " + why);
      continue;
    }
    JointVector q_retreat = q_drop;
    if (!line(q_retreat, poses.retreat, Phase::retreat, carries_.open, why)) {
      note(Stage::retreat, Phase::retreat, why);
      continue;
    }
    if (!route(q_retreat, scene_.task.home_joints_rad, carries_.open, routes[2], why)) {
      note(Stage::home, Phase::home, "home: " + why);
      continue;
    }
    // Blended waypoints first; where a blended corner is not clear, exact stops (the planned
    // lines themselves).
    const double blend =
        options_.waypoint_blend_s >= 0.0 ? options_.waypoint_blend_s : scene_.task.via_blend_s;
    for (const double b : {blend, 0.0}) {
      build(poses, routes, b, plan.sequence);
      if (!plan_within_torque(plan)) {
        continue;
      }
      const ClearanceReport report = check_sequence(check_, carries_, plan.sequence);
      if (!report.ok) {
        note(Stage::sequence, report.phase, report.refusal);
        if (b == 0.0) {
          break;
        }
        continue;
      }
      plan.via_used = !routes[1].direct;
      for (std::size_t i = 0; i < 3; ++i) {
        plan.waypoints[i] = static_cast<int>(routes[i].waypoints.size()) - 1;
      }
      if (plan.via_used) {
        // Why the straight joint move to the drop was not taken.
        const JointVector& from = q_withdrawn;
        const double span = (q_drop - from).cwiseAbs().maxCoeff();
        const int n = std::max(1, static_cast<int>(std::ceil(span / options_.edge_step_rad)));
        for (int k = 0; k <= n; ++k) {
          const JointVector qk = from + (static_cast<double>(k) / n) * (q_drop - from);
          if (const auto c = check_.check(qk, carries_.holding, scene_.task.clearance_m)) {
            plan.direct_refusal = format(
                "path too close to the %s: the %s comes within %.3f m of %s at %.0f %% of the "
                "direct joint move to the drop",
                c->obstacle.rfind("shelf", 0) == 0 ? "shelf" : "scene", c->part.c_str(),
                scene_.task.clearance_m, c->obstacle.c_str(), 100.0 * k / n);
            break;
          }
        }
      }
      return true;
    }
  }
  return false;
}

PickPlacePlan Search::run() {
  PickPlacePlan plan;
  plan.target_m = target_;
  plan.poses = pick_place_poses(scene_, target_);
  for (const Approach& approach : approaches()) {
    ++plan.approaches_tried;
    const PickPlacePoses poses = pick_place_poses(scene_, target_, approach);
    carries_ = carries_for(robot_, scene_, poses, target_);
    const auto pres = branches(poses.pregrasp, start_q_);
    if (pres.empty()) {
      kinematics::IkResult ik;
      const bool reach = ik_.solve(poses.pregrasp, start_q_, ik) == kinematics::IkStatus::ok;
      const Eigen::Vector3d x = poses.pregrasp.translation();
      note(Stage::pregrasp_ik, Phase::to_pregrasp,
           std::string("cannot plan to_pregrasp (") + (reach ? "out_of_limits" : "unreachable") +
               "): " +
               format(reach ? "pose (%.3f, %.3f, %.3f) m has no IK solution within the joint limits"
                            : "pose (%.3f, %.3f, %.3f) m is out of reach",
                      x.x(), x.y(), x.z()));
      continue;
    }
    for (const JointVector& q_pre : pres) {
      ++plan.ik_branches_tried;
      if (try_branch(poses, q_pre, plan)) {
        plan.ok = true;
        plan.poses = poses;
        plan.approach = approach;
        return plan;
      }
    }
  }
  plan.ok = false;
  plan.sequence.clear();
  plan.failed_phase = furthest_.phase;
  plan.reason = furthest_.reason +
                format(" (tried %d approaches, %d IK branches of the pre-grasp, %d of the drop)",
                       plan.approaches_tried, plan.ik_branches_tried, drop_branches_tried_);
  return plan;
}

}  // namespace

PickPlacePoses pick_place_poses(const config::SceneConfig& scene, const Eigen::Vector3d& target_m,
                                const Approach& approach) {
  const auto& task = scene.task;
  const Eigen::Matrix3d r = kinematics::rotation_from_rpy(0.0, 0.0, approach.yaw_rad);
  const Eigen::Vector3d along = r.col(0);
  PickPlacePoses poses;
  const Eigen::Vector3d grasp = target_m + r * task.grasp_offset_m - approach.depth_m * along +
                                approach.height_m * Eigen::Vector3d::UnitZ();
  poses.grasp = make_pose(r, grasp);
  poses.pregrasp = make_pose(r, grasp - approach.backoff_m * along);
  const Eigen::Vector3d lifted = grasp + task.lift_m * Eigen::Vector3d::UnitZ();
  poses.lifted = make_pose(r, lifted);
  poses.withdrawn = make_pose(r, lifted - task.withdraw_m * along);
  const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
  poses.bin_via = make_pose(identity, task.drop_position_m + task.bin_via_offset_m);
  poses.drop = make_pose(identity, task.drop_position_m);
  poses.retreat =
      make_pose(identity, task.drop_position_m + task.release_retreat_m * Eigen::Vector3d::UnitZ());
  return poses;
}

PickPlacePoses pick_place_poses(const config::SceneConfig& scene, const Eigen::Vector3d& target_m) {
  return pick_place_poses(scene, target_m, Approach{0.0, scene.task.pregrasp_backoff_m});
}

ClearanceReport check_shelf_clearance(const config::RobotConfig& robot,
                                      const config::SceneConfig& scene,
                                      const MotionSequence& planned) {
  SceneCheck check(robot, scene);
  // The default approach's grasp: the cylinder at -grasp_offset in the gripper frame.
  const Eigen::Vector3d target = Eigen::Vector3d::Zero();
  const PickPlacePoses poses = pick_place_poses(scene, target);
  return check_sequence(check, carries_for(robot, scene, poses, target), planned);
}

PickPlacePlan plan_pick_place(const config::RobotConfig& robot, const config::SceneConfig& scene,
                              const Eigen::Vector3d& target_m, const JointVector& start_q,
                              double speed_fraction, double period_s,
                              const PickPlaceSearch& search) {
  const auto began = std::chrono::steady_clock::now();
  Search s(robot, scene, target_m, start_q, speed_fraction, period_s, search);
  PickPlacePlan plan = s.run();
  plan.planning_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  return plan;
}

}  // namespace kr210::control
