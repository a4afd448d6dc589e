#pragma once
/// The pick-and-place job over the motion layer: from home, PTP to a pre-grasp pose in front of
/// the target, LIN approach, close (wait for the gripper), LIN lift and LIN withdraw out of the
/// shelf, PTP above the bin, open, LIN retreat up, PTP home. Every pose comes from the target
/// position and config/scene.yaml (task section); the gripper keeps base-frame orientation
/// (gripper x along base +x).
///
/// plan_pick_place searches, before any motion, for a sequence that is clear of the scene: the
/// moves that are not straight lines (to the pre-grasp, to the bin, home) are planned around it in
/// joint space (kr210::planning, OMPL RRTConnect with a fixed seed), the straight ones (approach,
/// lift, withdraw, retreat) are checked along their whole path, and when the default approach
/// fails it tries others (yaw about the cylinder's axis, a shorter back-off, other IK branches).
/// A target none of them serves is refused with the phase and what was tried.
/// run_pick_place executes a plan on a Controller (stepped or realtime clock), logs each phase
/// with its duration, and judges the result from the backend's ground truth: "placed" means the
/// cylinder ended at rest inside the bin's walls.
///
/// Threads: everything here is set-up code on one thread (allocates, may throw); the only
/// control-thread part is the internal cycle hook (noexcept, allocation free).

#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/sequence.hpp"
#include "kr210/hal/hardware.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace kr210::control {

/// How the gripper comes to the cylinder.
struct Approach {
  double yaw_rad = 0.0;    ///< approach direction about the vertical axis (0: along base +x)
  double backoff_m = 0.0;  ///< pre-grasp distance before the grasp along the approach
  /// Grasp point moved back along the approach from task.grasp_offset [m]: the fingers close
  /// with the cylinder's axis this far beyond their centre (still on the pads), which pulls the
  /// wrist out of a deep bay and shortens the reach.
  double depth_m = 0.0;
  /// Grasp point moved up the cylinder's axis [m] (negative: down): lifts the wrist (link_5)
  /// clear of the board the cylinder stands on, or lowers it for reach on the top board.
  double height_m = 0.0;
};

/// gripper_link poses of one pick-and-place (base_link).
struct PickPlacePoses {
  Pose pregrasp;
  Pose grasp;
  Pose lifted;
  Pose withdrawn;
  Pose bin_via;
  Pose drop;
  Pose retreat;
};
/// The default approach (along +x, task.pregrasp_backoff).
[[nodiscard]] PickPlacePoses pick_place_poses(const config::SceneConfig& scene,
                                              const Eigen::Vector3d& target_m);
/// The poses of one approach: the gripper turned by yaw about the vertical, the grasp at
/// task.grasp_offset in the turned frame (moved back by depth_m and up by height_m), the pre-grasp
/// backoff_m before it and the withdraw along the approach direction; bin, drop and retreat as the
/// default.
[[nodiscard]] PickPlacePoses pick_place_poses(const config::SceneConfig& scene,
                                              const Eigen::Vector3d& target_m,
                                              const Approach& approach);

/// First point of a planned path that comes too close to the shelf.
struct ClearanceReport {
  bool ok = true;
  int step = -1;
  Phase phase = Phase::idle;
  double t_s = 0.0;      ///< time into that step
  std::string part;      ///< "gripper", "right finger", "left finger", "held cylinder", a link
  std::string obstacle;  ///< "board 2", "upright 3", "floor"
  std::string refusal;   ///< the scene check's line (SceneCheck, PathContact::describe)
};
/// Samples every motion step of a planned sequence every task.check_step (and at each end) and
/// tests the robot, both fingers (open, or closed on the cylinder after a close) and the held
/// cylinder (between a close and the next open, from the motion after the lift on; grasped with
/// the default approach) against the scene grown by task.clearance. Allocates; not for the
/// control thread.
[[nodiscard]] ClearanceReport check_shelf_clearance(const config::RobotConfig& robot,
                                                    const config::SceneConfig& scene,
                                                    const MotionSequence& planned);

/// Knobs of the search (defaults: what the product uses).
struct PickPlaceSearch {
  std::uint32_t seed = 1;     ///< OMPL's seed for every planned segment
  int max_iterations = 3000;  ///< RRTConnect iterations per planned segment
  int max_ik_branches = 3;    ///< IK solutions tried per pre-grasp and per drop pose
  double edge_step_rad = 0.02;
  /// Blend of the planned waypoints [s] (approximate positioning); < 0: task.via_blend.
  double waypoint_blend_s = -1.0;
};

struct PickPlacePlan {
  bool ok = false;
  std::string reason;  ///< why refused (empty on ok)
  Phase failed_phase = Phase::idle;
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  PickPlacePoses poses;
  MotionSequence sequence;  ///< planned when ok
  Approach approach;        ///< the approach that was taken (ok)
  /// to_bin is planned around the scene through waypoints: the direct joint move to the drop is
  /// not clear (direct_refusal says why).
  bool via_used = false;
  std::string direct_refusal;
  /// Intermediate waypoints of the planned moves (to_pregrasp, to_bin, home).
  std::array<int, 3> waypoints{};
  int approaches_tried = 0;
  int ik_branches_tried = 0;  ///< pre-grasp IK solutions tried over all approaches
  /// Largest share of a drive's torque limit the sequence asks for (rigid-body model of the
  /// robot description; the planner keeps it at most 0.95 by slowing the joint at fault).
  double torque_ratio = 0.0;
  /// The speed fraction the sequence was planned at: the asked one, or lower where the drives'
  /// torque required it (torque_ratio).
  double speed_fraction = 1.0;
  double planning_time_s = 0.0;  ///< wall clock, for reports
};
/// Builds and plans the sequence from `start_q` (the controller's q_cmd) and checks it: the
/// approaches in turn (the default, then yawed by +-15 and +-30 deg, then shorter back-offs), for
/// each the pre-grasp IK branches nearest the start, the first whose whole sequence plans and
/// passes the check is taken. Joint moves are the direct line where that is clear, else a path
/// planned around the scene, passed without stopping at its waypoints (blended PTPs; exact
/// stops where the blend would not be clear). Deterministic for a given `search`.
/// Allocates; not for the control thread.
[[nodiscard]] PickPlacePlan plan_pick_place(const config::RobotConfig& robot,
                                            const config::SceneConfig& scene,
                                            const Eigen::Vector3d& target_m,
                                            const JointVector& start_q, double speed_fraction,
                                            double period_s, const PickPlaceSearch& search = {});

/// Where random targets are drawn from: the cylinder centre at x in [x_min_m, x_max_m], standing
/// on a board of one of the shelf's bays, at most max_off_centre_m from the bay's centre line
/// (issue 17's graspable region: the open gripper then clears the uprights by 3 cm).
struct TargetRegion {
  double x_min_m = 2.55;
  double x_max_m = 2.75;
  double max_off_centre_m = 0.25;
};
/// `count` targets from `seed` (mt19937, its raw output mapped by hand, so the list is the same
/// with any standard library): target i is the same for any count > i. Allocates.
[[nodiscard]] std::vector<Eigen::Vector3d> random_shelf_targets(const config::SceneConfig& scene,
                                                                int count, std::uint32_t seed,
                                                                const TargetRegion& region = {});

/// True when `position_m` (the cylinder centre) lies inside the bin's inner wall, above its floor
/// and below its rim.
[[nodiscard]] bool inside_bin(const config::BinConfig& bin, const Eigen::Vector3d& position_m);

struct PhaseRecord {
  Phase phase = Phase::idle;
  double duration_s = 0.0;
};

struct PickPlaceResult {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  bool refused = false;             ///< refused before any motion (see reason)
  bool sequence_done = false;       ///< the runner finished every step
  bool placement_measured = false;  ///< the backend has ground truth (object_pose)
  bool placed = false;              ///< at rest inside the bin (ground truth)
  bool via_used = false;            ///< to_bin was planned around the scene (see PickPlacePlan)
  Approach approach;                ///< the approach taken (not refused)
  double planning_time_s = 0.0;     ///< plan_pick_place's wall clock
  std::string reason;               ///< empty when placed; else why not
  Phase failed_phase = Phase::idle;
  double cycle_time_s = 0.0;  ///< sequence start to its end
  std::optional<Eigen::Vector3d> object_final_m;
  double max_following_error_rad = 0.0;  ///< max |q measured - q last commanded|, any joint
  std::uint64_t overruns = 0;
  std::uint64_t cycles =
      0;  ///< control cycles run, the controlled stop included (= telemetry rows)
  std::string telemetry_error;  ///< writing the telemetry failed (then not placed); empty if not
  std::vector<PhaseRecord> phases;
};

struct PickPlaceOptions {
  double speed_fraction = 1.0;  ///< (0, 1]
  /// Longest loop time a run may take at 100 % speed before it is stopped and reported as
  /// failed [s]; divided by speed_fraction (a run at 10 % may take 10 times as long).
  double timeout_s = 60.0;
  /// Realtime clock: start the control thread (else stepped: run cycles back to back).
  bool realtime = false;
  /// Called with one human-readable line per phase and per outcome (may be empty).
  std::function<void(const std::string&)> progress;
  /// An extra per-cycle hook (fault injection in tests); runs on the control thread after the
  /// task's own. Must outlive the run.
  CycleHook* extra_hook = nullptr;
  /// The planner's search (seed, iterations, branches).
  PickPlaceSearch search;
};

/// One whole pick-and-place of `target_m` on `hardware` (configured here; a fresh world per
/// call is expected): builds a Controller, activates it, plans from its command, refuses or
/// submits, runs to the end (stepped or realtime), lets the object settle for task.settle_time
/// (at rest: moved less than 2 mm over it; a cylinder still rolling inside the bin gets up to
/// three more settle times),
/// shuts the controller down and judges the result. Throws std::runtime_error on set-up
/// failures (backend configure/activate).
[[nodiscard]] PickPlaceResult run_pick_place(const config::RobotConfig& robot,
                                             const config::ControllerConfig& controller_config,
                                             const config::SceneConfig& scene,
                                             hal::HardwareInterface& hardware,
                                             const Eigen::Vector3d& target_m,
                                             const PickPlaceOptions& options);

}  // namespace kr210::control
