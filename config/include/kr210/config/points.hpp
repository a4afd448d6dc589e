#pragma once
/// Taught points (a points file, YAML; docs/programming.md): each a name, the joints [rad] and
/// the TCP pose they give in a base frame with a tool (fk at teach time, so a LIN to the point
/// can use the pose and a PTP the joints). `kr210ctl points save|list|show` read and write it.
/// Set-up code: allocates, throws ConfigError (reading) or std::runtime_error (writing).

#include "kr210/kinematics/model.hpp"

#include <string>
#include <vector>

namespace kr210::config {

struct TaughtPoint {
  std::string name;
  kinematics::JointVector joints_rad = kinematics::JointVector::Zero();
  std::string tool;                                      ///< the tool frame the pose is of
  std::string base;                                      ///< the base frame the pose is in
  kinematics::Pose pose = kinematics::Pose::Identity();  ///< TCP in the base frame
};

/// Longest list a points file may hold (the file is also bounded by kMaxConfigBytes).
inline constexpr std::size_t kMaxPoints = 10000;

/// The points of a file in file order (a file that does not exist: none). Names are unique,
/// non-empty, without spaces, quotes or slashes.
[[nodiscard]] std::vector<TaughtPoint> load_points(const std::string& path);
[[nodiscard]] std::vector<TaughtPoint> load_points_from_string(const std::string& text,
                                                               const std::string& name);
/// The YAML text of `points` (load_points_from_string reads it back exactly: 17 digits).
[[nodiscard]] std::string points_text(const std::vector<TaughtPoint>& points);
/// Writes the file whole (a temporary file renamed over it, so a crash leaves the old one).
void save_points(const std::string& path, const std::vector<TaughtPoint>& points);
/// Throws std::invalid_argument for a name the file could not hold.
void check_point_name(const std::string& name);

}  // namespace kr210::config
