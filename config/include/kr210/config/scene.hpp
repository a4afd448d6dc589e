#pragma once
/// The simulated world and the pick-and-place task (config/scene.yaml): shelf, bin, target
/// cylinder with its spawn locations, the task's poses and clearances, and the physics settings
/// of the simulator. Everything is in base_link coordinates [m, rad, kg, s].
/// Loading is set-up code: it allocates and throws ConfigError naming file, key, line, column.

#include "kr210/config/collision_model.hpp"

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

namespace kr210::config {

struct RobotConfig;  // robot.hpp

/// An axis-aligned box in base_link.
struct AlignedBox {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
};

struct ShelfConfig {
  double front_x_m = 2.49;
  double back_x_m = 2.91;
  double bottom_z_m = 0.189;
  double top_z_m = 3.189;
  double board_thickness_m = 0.10;
  std::vector<double> board_tops_m;                 ///< ascending; the last is the roof
  std::vector<std::array<double, 2>> uprights_y_m;  ///< [y_min, y_max], ascending
  double friction = 0.6;

  /// Boards then uprights as boxes (the collision geometry of the simulator and of the task).
  [[nodiscard]] std::vector<AlignedBox> boxes() const;
};

/// One place an object can stand: a board top between two uprights, under the next board.
struct ShelfBay {
  double y_min_m = 0.0;
  double y_max_m = 0.0;
  double floor_z_m = 0.0;    ///< board top
  double ceiling_z_m = 0.0;  ///< underside of the board above
};
/// The bays of a shelf, bottom row first, then by y.
[[nodiscard]] std::vector<ShelfBay> shelf_bays(const ShelfConfig& shelf);

struct BinConfig {
  Eigen::Vector2d center_xy_m = Eigen::Vector2d(0.0, 2.5);
  double bottom_z_m = 0.19;
  double inner_radius_m = 0.435;
  double outer_radius_m = 0.5;
  double height_m = 1.0;
  double floor_thickness_m = 0.046;
  int wall_segments = 12;
  double friction = 0.6;
};

struct TargetConfig {
  double radius_m = 0.05;
  double length_m = 0.25;
  double mass_kg = 0.05;
  double friction = 1.0;
  std::vector<Eigen::Vector3d> spawn_locations_m;  ///< cylinder centres; CLI index is 1-based
};

struct TaskConfig {
  Eigen::Matrix<double, 6, 1> home_joints_rad = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Vector3d grasp_offset_m = Eigen::Vector3d(-0.15, 0.0, 0.0);  ///< gripper_link - target
  double pregrasp_backoff_m = 0.25;
  double lift_m = 0.04;
  double withdraw_m = 0.35;
  Eigen::Vector3d drop_position_m = Eigen::Vector3d(-0.1, 2.5, 1.65);  ///< gripper_link
  /// Via point of the move to the bin, relative to the drop position: the arm swings round
  /// pulled in, clear of the shelf front, then reaches out over the bin.
  Eigen::Vector3d bin_via_offset_m = Eigen::Vector3d(0.0, -0.6, 0.1);
  /// Approximate positioning at the via point: the move to the via hands over to the move to the
  /// drop this long before it would stop [s] (0: exact stop at the via).
  double via_blend_s = 0.0;
  double release_retreat_m = 0.15;
  double clearance_m = 0.01;
  double check_step_s = 0.01;
  double grasp_timeout_s = 3.0;
  double settle_time_s = 0.5;
};

struct PhysicsConfig {
  double step_s = 0.001;
  int solver_iterations = 40;
  double position_gain_1_s = 60.0;
  double effort_scale = 1.0;
  int realtime_max_steps = 20;
  double contact_erp = 0.4;
  double contact_cfm = 1e-6;
  double max_correcting_velocity_m_s = 0.2;
  /// Rolling resistance of the cylinder on the scene (ODE rho) [m]; a lying cylinder stops.
  double rolling_friction_m = 0.002;
  double gripper_stop_velocity_m_s = 0.002;
  double gripper_stop_time_s = 0.05;
  /// While holding, the gap closing this much below the grasp gap means the object is gone [m].
  double gripper_loss_gap_m = 0.004;
};

/// One extra obstacle of scene.yaml `obstacles:` (a box or a cylinder), static, in base_link.
struct ObstacleConfig {
  std::string name;  ///< unique; the collision name is "obstacle.<name>"
  Shape shape;       ///< box or cylinder (axis = the pose's z)
};

struct SceneConfig {
  ShelfConfig shelf;
  BinConfig bin;
  TargetConfig target;
  TaskConfig task;
  PhysicsConfig physics;
  std::vector<ObstacleConfig> obstacles;  ///< optional in the file (none when absent)
};

/// Loads and validates a scene file (throws ConfigError naming file, key, line, column).
SceneConfig load_scene(const std::string& path);
/// The same from YAML text; `name` stands for the file in messages.
SceneConfig load_scene_from_string(const std::string& text, const std::string& name);
/// The same, also checking the scene against the robot that will run it: task.home_joints within
/// the joint limits (the error names the joint, the value and the range). Use these wherever the
/// robot is known.
SceneConfig load_scene(const std::string& path, const RobotConfig& robot);
SceneConfig load_scene_from_string(const std::string& text, const std::string& name,
                                   const RobotConfig& robot);
/// Path of the default scene file shipped in config/.
std::string default_scene_path();

}  // namespace kr210::config
