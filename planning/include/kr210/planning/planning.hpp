#pragma once
/// kr210::planning, the front door: collision-aware joint-space paths for the KR210.
///
/// JointPlanner plans a path of joint waypoints from a start to a goal configuration with OMPL's
/// RRTConnect, then shortens it (OMPL's PathSimplifier: vertex reduction, shortcuts, vertex
/// collapse). Validity is a callback, so the planner knows nothing of the robot's geometry: the
/// caller passes a check over the collision model (kr210::collision) with the gripper opening and
/// the held object of that phase. Every edge is checked at `edge_step_rad` (max-norm joint step).
///
/// Deterministic: each plan() runs with its own random generators seeded from options.seed and
/// stops after options.max_iterations tree extensions (never on the wall clock), so the same
/// start, goal, validity and options give the same path, in any thread and after any number of
/// other plans.
///
/// Threads: one JointPlanner per thread (plan() is not reentrant); the validity callback is
/// called on the calling thread only. Set-up code: everything here allocates and is not for the
/// control thread.

#include "kr210/kinematics/model.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace kr210::planning {

using kinematics::JointLimits;
using kinematics::JointVector;

/// True when the configuration is valid (free of collision, within whatever the caller checks).
using StateValidity = std::function<bool(const JointVector& q)>;

struct PlannerOptions {
  std::uint32_t seed = 42;      ///< random seed of every plan (non-zero)
  int max_iterations = 4000;    ///< RRTConnect iterations before giving up
  double edge_step_rad = 0.02;  ///< largest joint step (any joint) between checked states
  double range_rad = 1.0;       ///< longest tree extension (RRTConnect range, L2 norm) [rad]
  bool simplify = true;         ///< shorten the found path (PathSimplifier: vertices, shortcuts)
  /// Bounds of the search, tighter than the joint limits where wanted (joints 4 and 6 span
  /// +-350 deg; a search over all of it wanders). Empty: the limits.
  JointVector lower_rad = JointVector::Zero();
  JointVector upper_rad = JointVector::Zero();
};

enum class PathStatus : std::uint8_t {
  ok,
  invalid_input,  ///< NaN, start or goal outside the bounds
  start_invalid,  ///< the start configuration fails the validity check
  goal_invalid,   ///< the goal configuration fails the validity check
  not_found,      ///< no path within max_iterations
};
[[nodiscard]] const char* to_string(PathStatus status) noexcept;

struct JointPath {
  PathStatus status = PathStatus::invalid_input;
  std::vector<JointVector> waypoints;  ///< start first, goal last (on ok); every edge checked
  bool direct = false;                 ///< the straight joint line was free (no search ran)
  int iterations = 0;                  ///< RRTConnect iterations used
  std::int64_t validity_checks = 0;    ///< calls of the validity callback
  double planning_time_s = 0.0;        ///< wall clock, for reports only (never a limit)
  [[nodiscard]] bool ok() const noexcept { return status == PathStatus::ok; }
};

class JointPlanner {
 public:
  JointPlanner(const JointLimits& limits, const PlannerOptions& options);
  ~JointPlanner();
  JointPlanner(const JointPlanner&) = delete;
  JointPlanner& operator=(const JointPlanner&) = delete;
  JointPlanner(JointPlanner&&) noexcept;
  JointPlanner& operator=(JointPlanner&&) noexcept;

  /// A path from `start` to `goal`: the straight joint line when it is free, else RRTConnect and
  /// simplification. Allocates; calling thread only.
  [[nodiscard]] JointPath plan(const JointVector& start, const JointVector& goal,
                               const StateValidity& valid);

  /// True when every state on the straight joint line from a to b (both ends included, at
  /// edge_step_rad) is valid. `checks` (optional) counts the calls.
  [[nodiscard]] bool line_free(const JointVector& a, const JointVector& b,
                               const StateValidity& valid, std::int64_t* checks = nullptr) const;

  [[nodiscard]] const PlannerOptions& options() const noexcept { return options_; }

 private:
  struct Ompl;
  PlannerOptions options_;
  JointVector lower_rad_;
  JointVector upper_rad_;
  std::unique_ptr<Ompl> ompl_;
};

}  // namespace kr210::planning
