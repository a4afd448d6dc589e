#include "synthetic_telemetry.hpp"

#include "kr210/control/phase.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

namespace kr210::testing {
namespace {

using control::Phase;
using kinematics::JointVector;
using kinematics::Pose;

enum class ObjectMode { at_spawn, held, released };

struct Segment {
  Phase phase = Phase::idle;
  JointVector q0 = JointVector::Zero();
  JointVector q1 = JointVector::Zero();
  double duration_s = 0.0;
  double opening0_m = 0.0;
  double opening1_m = 0.0;
  bool holding = false;
  double start_s = 0.0;
};

/// Quintic blend s(tau) with zero velocity and acceleration at both ends, and its derivatives.
struct Blend {
  double s, ds, dds;
};
Blend quintic(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau;
  const double t3 = t2 * tau;
  return {t3 * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2),
          60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)};
}

struct Command {
  JointVector q, qd, qdd;
  double opening_m;
  const Segment* segment;
};

class Plan {
 public:
  void add(Segment segment) {
    segment.start_s = duration_;
    duration_ += segment.duration_s;
    segments_.push_back(segment);
  }
  double duration() const { return duration_; }
  const std::vector<Segment>& segments() const { return segments_; }

  Command at(double t) const {
    const Segment* seg = &segments_.back();
    for (const auto& s : segments_) {
      if (t < s.start_s + s.duration_s) {
        seg = &s;
        break;
      }
    }
    const double T = seg->duration_s;
    const Blend b = quintic(T > 0.0 ? (t - seg->start_s) / T : 1.0);
    const JointVector dq = seg->q1 - seg->q0;
    Command c;
    c.q = seg->q0 + dq * b.s;
    c.qd = T > 0.0 ? JointVector(dq * (b.ds / T)) : JointVector::Zero();
    c.qdd = T > 0.0 ? JointVector(dq * (b.dds / (T * T))) : JointVector::Zero();
    c.opening_m = seg->opening0_m + (seg->opening1_m - seg->opening0_m) * b.s;
    c.segment = seg;
    return c;
  }

 private:
  std::vector<Segment> segments_;
  double duration_ = 0.0;
};

JointVector solve(const kinematics::RobotModel& model, const Eigen::Vector3d& position,
                  const JointVector& seed, const char* what) {
  Pose target = Pose::Identity();
  target.translation() = position;
  kinematics::IkResult result;
  const auto status = kinematics::inverse(model, target, seed, result);
  if (status != kinematics::IkStatus::ok)
    throw std::runtime_error(std::string("synthetic run: no IK solution for the ") + what +
                             " at (" + std::to_string(position.x()) + ", " +
                             std::to_string(position.y()) + ", " + std::to_string(position.z()) +
                             "), status " + std::to_string(static_cast<int>(status)));
  const auto best = kinematics::select_nearest(model, result, seed);
  if (!best)
    throw std::runtime_error(std::string("synthetic run: no in-limit IK solution for the ") + what);
  return result.solutions[static_cast<std::size_t>(*best)].q;
}

/// Duration of a quintic joint move that keeps every joint within `fraction` of its limits.
double move_duration(const kinematics::JointLimits& limits, const JointVector& dq,
                     double fraction) {
  double T = 0.4;
  for (int j = 0; j < 6; ++j) {
    const double d = std::abs(dq[j]);
    T = std::max(T, 1.875 * d / (fraction * limits.velocity_rad_s[j]));  // peak ds = 1.875
    if (limits.acceleration_rad_s2[j] > 0.0)                             // peak dds = 5.7735
      T = std::max(T, std::sqrt(5.7735 * d / (fraction * limits.acceleration_rad_s2[j])));
  }
  return T;
}

void put(std::string& out, double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  out += buffer;
}

}  // namespace

SyntheticRun make_synthetic_run(const config::RobotConfig& robot, const config::SceneConfig& scene,
                                const SyntheticOptions& options) {
  const auto& model = robot.model;
  const auto& task = scene.task;
  const auto& spawns = scene.target.spawn_locations_m;
  if (options.target < 1 || options.target > static_cast<int>(spawns.size()))
    throw std::runtime_error("synthetic run: target out of range");
  const Eigen::Vector3d object0 = spawns[static_cast<std::size_t>(options.target - 1)];
  const Eigen::Vector3d grasp = object0 + task.grasp_offset_m;
  const Eigen::Vector3d pregrasp = grasp - Eigen::Vector3d(task.pregrasp_backoff_m, 0, 0);
  const Eigen::Vector3d lifted = grasp + Eigen::Vector3d(0, 0, task.lift_m);
  const Eigen::Vector3d withdrawn = lifted - Eigen::Vector3d(task.withdraw_m, 0, 0);
  const Eigen::Vector3d drop = task.drop_position_m;
  const Eigen::Vector3d retreat = drop + Eigen::Vector3d(0, 0, task.release_retreat_m);

  const JointVector q_home = task.home_joints_rad;
  const JointVector q_pre = solve(model, pregrasp, q_home, "pre-grasp");
  const JointVector q_grasp = solve(model, grasp, q_pre, "grasp");
  const JointVector q_lift = solve(model, lifted, q_grasp, "lift");
  const JointVector q_out = solve(model, withdrawn, q_lift, "withdraw");
  const JointVector q_drop = solve(model, drop, q_out, "drop");
  const JointVector q_retreat = solve(model, retreat, q_drop, "retreat");

  const auto& g = robot.gripper;
  const double open_gap = g.gap_at_zero_m - 2.0 * g.open_command_m;
  const double held_gap = 2.0 * scene.target.radius_m;  // the cylinder stops the fingers

  Plan plan;
  const auto hold = [&](Phase phase, const JointVector& q, double duration, double o0, double o1,
                        bool holding) {
    plan.add({phase, q, q, duration, o0, o1, holding, 0.0});
  };
  const auto move = [&](Phase phase, const JointVector& q0, const JointVector& q1, double opening,
                        bool holding) {
    const double T =
        move_duration(model.limits, q1 - q0, options.speed_fraction) / options.overspeed;
    plan.add({phase, q0, q1, T, opening, opening, holding, 0.0});
  };
  hold(Phase::idle, q_home, 0.3, open_gap, open_gap, false);
  move(Phase::to_pregrasp, q_home, q_pre, open_gap, false);
  move(Phase::approach, q_pre, q_grasp, open_gap, false);
  hold(Phase::grasp, q_grasp, 0.6, open_gap, held_gap, false);
  move(Phase::lift, q_grasp, q_lift, held_gap, true);
  move(Phase::lift, q_lift, q_out, held_gap, true);
  move(Phase::to_bin, q_out, q_drop, held_gap, true);
  hold(Phase::release, q_drop, 0.5, held_gap, open_gap, false);
  move(Phase::retreat, q_drop, q_retreat, open_gap, false);
  move(Phase::home, q_retreat, q_home, open_gap, false);
  hold(Phase::done, q_home, 0.3, open_gap, open_gap, false);

  std::mt19937 rng(options.seed);
  std::normal_distribution<double> position_noise(0.0, 2e-5);     // [rad], encoder quantisation
  std::exponential_distribution<double> latency_tail(1.0 / 8.0);  // mean 8 us
  std::exponential_distribution<double> compute_tail(1.0 / 2.0);

  SyntheticRun run;
  std::string& out = run.csv;
  out = "t_s,cycle,phase,safety";
  for (const char* group : {"q_cmd_", "qd_cmd_", "qdd_cmd_", "q_", "qd_", "follow_err_"})
    for (int j = 1; j <= 6; ++j)
      out += std::string(",") + group + std::to_string(j);
  out +=
      ",gripper_opening_m,gripper_holding,obj_x,obj_y,obj_z,obj_qx,obj_qy,obj_qz,obj_qw,"
      "wakeup_latency_us,compute_us,overrun\n";

  const double floor_z =
      scene.bin.bottom_z_m + scene.bin.floor_thickness_m + scene.target.length_m / 2.0;
  Pose object = Pose::Identity();
  object.translation() = object0;
  Pose grip_to_object = Pose::Identity();
  bool was_holding = false;
  double release_t = -1.0;
  Eigen::Vector3d release_position = Eigen::Vector3d::Zero();
  const auto cycles = static_cast<std::size_t>(std::ceil(plan.duration() / options.period_s)) + 1;
  // Sample times for the cross-checks: the middle of each segment and the end, on a 20 ms grid
  // (the replay's default rate) so that the replay shows exactly these rows.
  std::vector<std::size_t> sample_cycles;
  const auto grid = static_cast<std::size_t>(std::lround(0.02 / options.period_s));
  for (const auto& s : plan.segments())
    sample_cycles.push_back(std::lround((s.start_s + s.duration_s / 2.0) / options.period_s) /
                            grid * grid);
  sample_cycles.push_back((cycles - 1) / grid * grid);

  for (std::size_t i = 0; i < cycles; ++i) {
    const double t = static_cast<double>(i) * options.period_s;
    const Command cmd = plan.at(t);
    const Command lagged = plan.at(std::max(0.0, t - options.lag_s));
    JointVector q = lagged.q;
    for (int j = 0; j < 6; ++j)
      q[j] += position_noise(rng);
    const JointVector qd = lagged.qd;
    const Pose gripper = kinematics::forward(model, q);
    const bool holding = cmd.segment->holding;
    if (holding && !was_holding)
      grip_to_object = gripper.inverse() * object;
    if (holding) {
      object = gripper * grip_to_object;
    } else if (was_holding) {
      release_t = t;
      release_position = object.translation();
    }
    if (release_t >= 0.0) {
      // Free fall from the release point until it stands on the bin floor.
      const double fall = 0.5 * 9.81 * (t - release_t) * (t - release_t);
      Eigen::Vector3d p = release_position;
      p.z() = std::max(floor_z, release_position.z() - fall);
      object.translation() = p;
    }
    was_holding = holding;
    const Eigen::Quaterniond rotation(object.linear());

    put(out, t);
    out +=
        ',' + std::to_string(i) + ',' + std::to_string(static_cast<int>(cmd.segment->phase)) + ",0";
    for (const JointVector* v :
         std::array<const JointVector*, 5>{&cmd.q, &cmd.qd, &cmd.qdd, &q, &qd})
      for (int j = 0; j < 6; ++j) {
        out += ',';
        put(out, (*v)[j]);
      }
    for (int j = 0; j < 6; ++j) {
      out += ',';
      put(out, cmd.q[j] - q[j]);
    }
    const double values[] = {cmd.opening_m,
                             holding ? 1.0 : 0.0,
                             object.translation().x(),
                             object.translation().y(),
                             object.translation().z(),
                             rotation.x(),
                             rotation.y(),
                             rotation.z(),
                             rotation.w(),
                             20.0 + latency_tail(rng),
                             6.0 + compute_tail(rng),
                             0.0};
    for (const double v : values) {
      out += ',';
      put(out, v);
    }
    out += '\n';
    if (std::find(sample_cycles.begin(), sample_cycles.end(), i) != sample_cycles.end()) {
      ExpectedSample sample;
      sample.t_s = t;
      for (int j = 0; j < 6; ++j)
        sample.q[static_cast<std::size_t>(j)] = q[j];
      sample.gripper_m = gripper.translation();
      run.samples.push_back(sample);
    }
  }
  run.rows = cycles;
  run.final_object_m = object.translation();
  run.duration_s = static_cast<double>(cycles - 1) * options.period_s;
  return run;
}

std::string expected_json(const SyntheticRun& run, const config::SceneConfig& scene) {
  std::string out = "{\"duration\":";
  put(out, run.duration_s);
  out += ",\"samples\":[";
  for (std::size_t i = 0; i < run.samples.size(); ++i) {
    const auto& s = run.samples[i];
    out += i ? ",{\"t\":" : "{\"t\":";
    put(out, s.t_s);
    out += ",\"q\":[";
    for (std::size_t j = 0; j < 6; ++j) {
      if (j)
        out += ',';
      put(out, s.q[j]);
    }
    out += "],\"gripper\":[";
    put(out, s.gripper_m.x());
    out += ',';
    put(out, s.gripper_m.y());
    out += ',';
    put(out, s.gripper_m.z());
    out += "]}";
  }
  out += "],\"final_object\":[";
  put(out, run.final_object_m.x());
  out += ',';
  put(out, run.final_object_m.y());
  out += ',';
  put(out, run.final_object_m.z());
  out += "],\"bin\":{\"center\":[";
  put(out, scene.bin.center_xy_m.x());
  out += ',';
  put(out, scene.bin.center_xy_m.y());
  out += "],\"inner_radius\":";
  put(out, scene.bin.inner_radius_m);
  out += ",\"bottom_z\":";
  put(out, scene.bin.bottom_z_m);
  out += ",\"height\":";
  put(out, scene.bin.height_m);
  out += "}}\n";
  return out;
}

}  // namespace kr210::testing
