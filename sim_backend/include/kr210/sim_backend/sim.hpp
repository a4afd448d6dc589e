#pragma once
/// kr210::sim_backend, the front door: the KR210, its gripper, the shelf, the bin and the target
/// cylinder as an ODE rigid-body world behind the HAL interface.
///
/// - Arm: six bodies (link_6 carries gripper_link) with the masses and inertias of the robot
///   config, hinge joints at the URDF origins and axes; the base is the static world.
/// - Drives: cascaded position servo. The position loop gives a velocity set-point
///   `v = v_ff + position_gain * (q_cmd - q)`; the velocity loop is ODE's implicit joint motor,
///   whose torque is bounded by effort_limit * effort_scale. No extra gravity model: the velocity
///   loop rejects gravity as a stiff drive does, until the torque saturates (then the arm sags).
///   Measured position and velocity come from the physics (multi-turn unwrapped hinge angles).
/// - Gripper: two slider fingers driven at the finger speed with the force limit
///   min(command.max_force_n, finger effort, set_gripper_force_limit). Grasping is contact and
///   friction only. `done` = both fingers stopped for gripper_stop_time; `holding` = done while
///   closing, short of the close position, pushing with at least half the force limit.
/// - Collision geometry: the collision model of the configs (config/collision_model.hpp), the
///   same shapes the planner's checker uses: every link, the gripper base and the fingers collide
///   with the floor, the shelf, the bin and the obstacles (a static ODE space, culled by
///   bounding boxes and category bits), with the object, and with each other in the checked self
///   pairs. Every such contact is physical; all but the gripper's and the fingers' with the object
///   are collisions, reported through HardwareInterface::collision() (the first pair since the
///   last read, with its depth) as a drive's collision detection would.
/// - Clocks: stepped (each write steps period / step fixed steps: deterministic) or realtime
///   (each write steps as many fixed steps as wall time passed, at most realtime_max_steps).
///
/// Threads: construction and lifecycle calls on a set-up thread (they allocate); read, write and
/// the ground-truth getters on the control thread only (noexcept; ODE keeps its step arena
/// between steps). The world is built in configure().

#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/hal/hardware.hpp"

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>

namespace kr210::sim {

enum class ClockMode : std::uint8_t { stepped, realtime };

struct SimOptions {
  ClockMode clock = ClockMode::stepped;
  /// Cylinder centre at start; none = no object in the world.
  std::optional<Eigen::Vector3d> object_position_m;
  /// Upper bound on the grip force [N] (a weak or broken gripper); infinity = none.
  double gripper_force_limit_n = std::numeric_limits<double>::infinity();
};

/// Ground-truth counters of a run (control thread).
struct SimStats {
  std::int64_t steps = 0;              ///< physics steps taken
  hal::JointVector max_abs_torque_nm;  ///< largest drive torque seen, per joint
  hal::JointVector torque_limit_nm;    ///< the drive torque bound, per joint
  std::int64_t saturated_steps = 0;    ///< steps where any arm drive was at its torque bound
  /// Collision onsets (a robot contact other than the gripper and fingers with the object) and
  /// their contact points, over the run; the last one is in collision() after each read.
  std::int64_t collision_events = 0;
  std::int64_t collision_contacts = 0;
};

class SimBackend final : public hal::HardwareInterface {
 public:
  /// Keeps copies of the configs; builds nothing yet (configure does).
  SimBackend(const config::RobotConfig& robot, const config::SceneConfig& scene,
             SimOptions options);
  ~SimBackend() override;
  SimBackend(const SimBackend&) = delete;
  SimBackend& operator=(const SimBackend&) = delete;

  [[nodiscard]] const char* name() const noexcept override { return "sim"; }
  /// Builds the world with the arm at the scene's home joints and the gripper open.
  [[nodiscard]] hal::Status configure() override;
  [[nodiscard]] hal::Status activate() override;
  [[nodiscard]] hal::Status deactivate() override;
  [[nodiscard]] hal::Status shutdown() override;
  /// Measured joint and gripper state from the physics; stamp = `time`.
  [[nodiscard]] hal::ReturnType read(hal::Duration time, hal::Duration period) noexcept override;
  /// Applies the command and advances the world (see the clock modes above).
  [[nodiscard]] hal::ReturnType write(hal::Duration time, hal::Duration period) noexcept override;

  /// Pose of the cylinder's centre (axis = local z); false when there is none (removed).
  [[nodiscard]] bool object_pose(Eigen::Isometry3d& pose) const noexcept override;

  // ---- Ground truth and test hooks (control thread, or while the loop is stopped) ----
  /// Linear velocity of the cylinder [m/s] (zero without one).
  [[nodiscard]] Eigen::Vector3d object_velocity() const noexcept;
  /// Contact points between the fingers and the cylinder in the last step (each finger).
  [[nodiscard]] std::array<int, 2> finger_contacts() const noexcept;
  /// Takes the cylinder out of the world (the slip test); the fingers then close on nothing.
  void remove_object() noexcept;
  /// Caps the grip force [N]; 0 makes every grasp fail.
  void set_gripper_force_limit(double force_n) noexcept;
  /// Advances the world by `steps` fixed steps with the current command (tests).
  void step(int steps) noexcept;
  [[nodiscard]] double sim_time_s() const noexcept;
  [[nodiscard]] const SimStats& stats() const noexcept { return stats_; }
  [[nodiscard]] ClockMode clock() const noexcept { return options_.clock; }

 private:
  struct World;
  void step_once() noexcept;
  void update_state() noexcept;

  config::RobotConfig robot_;
  config::SceneConfig scene_;
  SimOptions options_;
  std::unique_ptr<World> world_;
  SimStats stats_{};
};

}  // namespace kr210::sim
