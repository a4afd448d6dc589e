// The server's guard of planned moves: the scene check before a move is submitted, and the
// recovery after an acknowledged collision.
#include "motion_guard.hpp"

#include <algorithm>

namespace kr210::server::detail {
namespace {

/// The recovery state is recomputed at most this often (the stream asks for the status at up to
/// 100 Hz; one distance query over every pair takes a fraction of a millisecond).
constexpr auto kUpdateEvery = std::chrono::milliseconds(20);
/// While recovering a jog keeps the distance the arm has, less this [m] (the distance is
/// refreshed every kUpdateEvery), and at least kJogFloorM: in a penetration no jog runs.
constexpr double kJogToleranceM = 5e-4;
constexpr double kJogFloorM = 1e-4;

}  // namespace

MotionGuard::MotionGuard(const config::RobotConfig& robot, const config::SceneConfig& scene,
                         const GuardOptions& options)
    : robot_(robot), options_(options), check_(robot, scene) {}

std::optional<MotionGuard::Refusal> MotionGuard::check(const control::Trajectory& trajectory,
                                                       const control::ControllerStatus& s) {
  std::lock_guard<std::mutex> lock(mutex_);
  updated_ = {};
  update(s);
  if (!options_.check_motions && !recovering_) {
    return std::nullopt;
  }
  const control::Carry carry = control::carry_at_opening(robot_, s.gripper.opening_m);
  const auto hit = check_.check_path(trajectory, carry, control::StartWithin::may_leave);
  if (!hit) {
    return std::nullopt;
  }
  Refusal r;
  r.message = "refused before any motion: " + hit->describe();
  r.detail = nlohmann::json{{"refused", true},
                            {"part", hit->contact.part},
                            {"obstacle", hit->contact.obstacle},
                            {"clearance_m", hit->clearance_m},
                            {"t_s", hit->t_s},
                            {"percent", hit->percent()},
                            {"duration_s", hit->duration_s},
                            {"recovering", recovering_}};
  if (hit->closer) {
    r.detail["start_distance_m"] = hit->start_distance_m;
    r.detail["distance_m"] = hit->distance_m;
  }
  return r;
}

void MotionGuard::collision_acknowledged(const control::FaultInfo& fault) {
  std::lock_guard<std::mutex> lock(mutex_);
  recovering_ = true;
  part_ = fault.part.data();
  obstacle_ = fault.obstacle.data();
  clearance_m_ = -fault.value;  // the penetration depth, until the first update
  updated_ = {};
  if (jog_ != nullptr) {
    jog_->set_clearance(kJogFloorM);
  }
}

nlohmann::json MotionGuard::recovering(const control::ControllerStatus& s) {
  std::lock_guard<std::mutex> lock(mutex_);
  update(s);
  if (!recovering_) {
    return nullptr;
  }
  return nlohmann::json{{"link", part_},
                        {"object", obstacle_},
                        {"clearance_m", clearance_m_},
                        {"required_m", check_.clearance_m()},
                        {"speed_pct", options_.recovery_speed_pct}};
}

double MotionGuard::speed_fraction(double fraction) {
  std::lock_guard<std::mutex> lock(mutex_);
  return recovering_ ? std::min(fraction, options_.recovery_speed_pct / 100.0) : fraction;
}

void MotionGuard::update(const control::ControllerStatus& s) {
  if (!recovering_) {
    return;
  }
  const auto now = std::chrono::steady_clock::now();
  if (now - updated_ < kUpdateEvery) {
    return;
  }
  updated_ = now;
  const control::Clearance c =
      check_.clearance(s.q, control::carry_at_opening(robot_, s.gripper.opening_m));
  clearance_m_ = c.distance_m;
  if (c.clear) {
    recovering_ = false;
    if (jog_ != nullptr) {
      jog_->set_clearance(check_.clearance_m());
    }
    return;
  }
  if (jog_ != nullptr) {
    jog_->set_clearance(std::max(kJogFloorM, c.distance_m - kJogToleranceM));
  }
  // The pair that is closest now (the arm may leave one contact for another).
  part_ = c.pair.part;
  obstacle_ = c.pair.obstacle;
}

}  // namespace kr210::server::detail
