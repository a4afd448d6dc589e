#pragma once
// The server's guard of planned moves (internal to kr210::server): every PTP and LIN of the API is
// checked against the scene with control::SceneCheck before it is submitted, and after a
// collision fault has been acknowledged the server is "recovering" until the arm is clear again:
// then only moves that increase the clearance are accepted, at a reduced speed.
//
// Threads: every member may be called from any thread (one mutex: the scene check's workspace
// and the recovery state). Allocates; never on the control thread.

#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/scene_check.hpp"
#include "kr210/server/jog.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <mutex>
#include <optional>
#include <string>

namespace kr210::server::detail {

struct GuardOptions {
  /// Check every planned move against the scene (off: serve --no-motion-check, for tests that
  /// make a collision on purpose; the recovery rule still applies, and jogs are still checked).
  bool check_motions = true;
  /// Speed cap while recovering [%] (1..100).
  double recovery_speed_pct = 10.0;
};

class MotionGuard {
 public:
  MotionGuard(const config::RobotConfig& robot, const config::SceneConfig& scene,
              const GuardOptions& options);
  MotionGuard(const MotionGuard&) = delete;
  MotionGuard& operator=(const MotionGuard&) = delete;

  /// Why the trajectory (planned from s.q_cmd with the gripper as in s) may not run: the scene
  /// check's line and its fields (part, obstacle, clearance_m, t_s, percent, recovering).
  struct Refusal {
    std::string message;
    nlohmann::json detail;
  };
  [[nodiscard]] std::optional<Refusal> check(const control::Trajectory& trajectory,
                                             const control::ControllerStatus& s);

  /// The collision fault `fault` has been acknowledged: recovering from that contact.
  void collision_acknowledged(const control::FaultInfo& fault);
  /// {"link", "object", "clearance_m"} while recovering, else null. Ends the recovery once the
  /// measured joints s.q are clear of the scene by the clearance.
  [[nodiscard]] nlohmann::json recovering(const control::ControllerStatus& s);
  /// The speed fraction a move asked for at `fraction` runs at (capped while recovering).
  [[nodiscard]] double speed_fraction(double fraction);
  /// The jog's predictive check, told the clearance a jog must keep: the scene's, or while
  /// recovering the distance the arm has now (a jog may not come closer), none in a penetration.
  void set_jog_guard(SceneJogGuard* jog) noexcept { jog_ = jog; }

 private:
  /// With the mutex held: refreshes the recovery state from s.q.
  void update(const control::ControllerStatus& s);

  const config::RobotConfig& robot_;
  GuardOptions options_;
  SceneJogGuard* jog_ = nullptr;
  std::mutex mutex_;
  control::SceneCheck check_;
  bool recovering_ = false;
  std::string part_;
  std::string obstacle_;
  double clearance_m_ = 0.0;
  std::chrono::steady_clock::time_point updated_{};
};

}  // namespace kr210::server::detail
