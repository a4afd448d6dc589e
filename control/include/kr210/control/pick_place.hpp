#pragma once
/// The pick-and-place job over the motion layer: from home, PTP to a pre-grasp pose in front of
/// the target, LIN approach, close (wait for the gripper), LIN lift and LIN withdraw out of the
/// shelf, PTP above the bin, open, LIN retreat up, PTP home. Every pose comes from the target
/// position and config/scene.yaml (task section); the gripper keeps base-frame orientation
/// (gripper x along base +x).
///
/// plan_pick_place refuses, before any motion, a target whose sequence cannot be planned
/// (unreachable, limits, singular) or whose planned path brings the gripper box, the fingers or
/// the held cylinder closer than task.clearance to a shelf board or upright.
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

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace kr210::control {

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
[[nodiscard]] PickPlacePoses pick_place_poses(const config::SceneConfig& scene,
                                              const Eigen::Vector3d& target_m);

/// First point of a planned path that comes too close to the shelf.
struct ClearanceReport {
  bool ok = true;
  int step = -1;
  Phase phase = Phase::idle;
  double t_s = 0.0;      ///< time into that step
  std::string part;      ///< "gripper", "right finger", "left finger", "held cylinder"
  std::string obstacle;  ///< "board 2", "upright 3"
};
/// Samples every motion step of a planned sequence every task.check_step (and at each end) and
/// tests the gripper box, both fingers (open, or closed on the cylinder after a close) and the
/// held cylinder (between a close and the next open) against the shelf boxes grown by
/// task.clearance. Allocates; not for the control thread.
[[nodiscard]] ClearanceReport check_shelf_clearance(const config::RobotConfig& robot,
                                                    const config::SceneConfig& scene,
                                                    const MotionSequence& planned);

struct PickPlacePlan {
  bool ok = false;
  std::string reason;  ///< why refused (empty on ok)
  Phase failed_phase = Phase::idle;
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  PickPlacePoses poses;
  MotionSequence sequence;  ///< planned when ok
  /// to_bin goes through poses.bin_via: the direct joint move to the drop is not clear of the
  /// shelf (direct_refusal says why).
  bool via_used = false;
  std::string direct_refusal;
};
/// Builds and plans the sequence from `start_q` (the controller's q_cmd) and checks it. to_bin is
/// a direct joint move to the drop when that passes the clearance check, else it goes through
/// the via point (scene task.bin_via_offset).
[[nodiscard]] PickPlacePlan plan_pick_place(const config::RobotConfig& robot,
                                            const config::SceneConfig& scene,
                                            const Eigen::Vector3d& target_m,
                                            const JointVector& start_q, double speed_fraction,
                                            double period_s);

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
  bool via_used = false;            ///< to_bin went through the via point (see PickPlacePlan)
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
};

/// One whole pick-and-place of `target_m` on `hardware` (configured here; a fresh world per
/// call is expected): builds a Controller, activates it, plans from its command, refuses or
/// submits, runs to the end (stepped or realtime), lets the object settle for task.settle_time,
/// shuts the controller down and judges the result. Throws std::runtime_error on set-up
/// failures (backend configure/activate).
[[nodiscard]] PickPlaceResult run_pick_place(const config::RobotConfig& robot,
                                             const config::ControllerConfig& controller_config,
                                             const config::SceneConfig& scene,
                                             hal::HardwareInterface& hardware,
                                             const Eigen::Vector3d& target_m,
                                             const PickPlaceOptions& options);

}  // namespace kr210::control
