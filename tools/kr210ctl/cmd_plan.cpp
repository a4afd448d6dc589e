// kr210ctl plan: plan a PTP, LIN or CIRC motion and print it as CSV sampled at the control period.
//
//   kr210ctl plan ptp Q1..Q6 [--from Q1..Q6] [--deg] [--speed PCT] [--period S] [--config FILE]
//                            [--scene FILE | --no-scene]
//   kr210ctl plan lin X Y Z ROLL PITCH YAW [--from Q1..Q6] [--deg] [--speed PCT] [--period S]
//   kr210ctl plan circ VX VY VZ X Y Z ROLL PITCH YAW [same options]: an arc through the
//       auxiliary point V to the pose (docs/programming.md)
//   lin and circ also take --tool NAME --base NAME [--frames FILE] (the pose is that tool's TCP
//   in that base frame) and --tcp-speed M_S / --tcp-turn-speed RAD_S instead of --speed.
//
// Output: a header row, then one row per period from t = 0 to the end (the last row is the end
// state at rest): t,q1..q6,qd1..qd6,qdd1..qdd6 in seconds, rad, rad/s, rad/s^2 (a contract).
// LIN targets are metres and radians (URDF roll-pitch-yaw of gripper_link in base_link).
// --from defaults to all joints zero, at rest. Joints are radians, or degrees with --deg (also
// the LIN target's angles). --speed is the override in percent, 1 to 100.
// The CSV is bounded: a move longer than kMaxRows samples is refused (raise --period).
// The planned path is checked against the scene (--scene, default config/scene.yaml; the gripper
// open) as pick-and-place checks its paths: a path closer than task.clearance to it is refused,
// naming the part, the object and where along the path. --no-scene: the bare arm.
// Exit status: 0 planned, 1 refused by the planner or the scene check (the reason is printed to
// stderr), 2 bad
// arguments or configuration: a bad number, a joint outside its limits (named with its limits),
// a LIN position further than 100 m.
#include "cli_util.hpp"
#include "command.hpp"
#include "frames_cli.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/motion/motion.hpp"
#include "scene_option.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace kr210::cli {
namespace {

using motion::JointVector;
using motion::Pose;

struct PlanOptions {
  std::vector<double> values;  // 6 joints (ptp) or x y z roll pitch yaw (lin)
  std::vector<double> from;
  bool degrees = false;
  double speed_pct = 100.0;
  double period_s = 1e-3;
  std::string config = config::default_robot_path();
  std::vector<double> via;            // circ: the auxiliary point X Y Z [m] (in the base frame)
  FrameOptions frames;                // lin, circ
  double tcp_speed_m_s = 0.0;         // > 0: the TCP speed (lin, circ) instead of --speed
  double tcp_turn_speed_rad_s = 0.0;  // > 0: the orientation rate (lin, circ)
  SceneOption scene;
};

/// Shortest sample period: 10 kHz, above the fastest loop kr210ctl runs (4 kHz). The LIN planner
/// keeps a table of the whole path at this period, so the floor also bounds its memory.
constexpr double kMinPeriodS = 1e-4;

/// Longest CSV printed: 10 million rows (about 2 GB; at the 1 ms default, 2.8 h of motion).
constexpr double kMaxRows = 1e7;

void print_csv(const motion::Trajectory& traj, double period_s) {
  const double rows = std::ceil(traj.duration_s() / period_s - 1e-9) + 1.0;
  if (!(rows <= kMaxRows)) {
    throw UsageError("the move takes " + std::to_string(traj.duration_s()) + " s: at --period " +
                     std::to_string(period_s) + " s that is more than " +
                     std::to_string(static_cast<long long>(kMaxRows)) +
                     " rows; raise --period or --speed");
  }
  std::printf("t");
  for (const char* name : {"q", "qd", "qdd"}) {
    for (int i = 1; i <= 6; ++i) {
      std::printf(",%s%d", name, i);
    }
  }
  std::printf("\n");
  const auto n = static_cast<long>(std::ceil(traj.duration_s() / period_s - 1e-9));
  motion::JointState s;
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * period_s;
    traj.sample(t, s);
    std::printf("%.6f", t);
    for (const JointVector* v : {&s.q, &s.qd, &s.qdd}) {
      for (int i = 0; i < 6; ++i) {
        std::printf(",%.9g", (*v)[i]);
      }
    }
    std::printf("\n");
  }
}

int run_plan(const PlanOptions& opt, bool lin) {
  const bool circ = lin && !opt.via.empty();
  // The validators have checked every number and range; these guard the library calls.
  if (!(opt.speed_pct >= kMinSpeedPercent && opt.speed_pct <= kMaxSpeedPercent)) {
    throw UsageError("--speed " + std::to_string(opt.speed_pct) + " is outside [1, 100] %");
  }
  if (!(opt.period_s >= kMinPeriodS && opt.period_s <= 1.0)) {
    throw UsageError("--period " + std::to_string(opt.period_s) + " is outside [1e-4, 1] s");
  }
  if (lin) {
    check_position(Eigen::Vector3d(opt.values[0], opt.values[1], opt.values[2]),
                   "plan lin: the target position");
  }
  if (circ) {
    check_position(Eigen::Vector3d(opt.via[0], opt.via[1], opt.via[2]),
                   "plan circ: the auxiliary point");
  }
  const config::RobotConfig robot = config::load_robot(opt.config);
  const kinematics::RobotModel& model = robot.model;
  const JointVector from =
      opt.from.empty() ? JointVector::Zero() : joints_from(opt.from, opt.degrees, "--from");
  check_joint_limits(model, from, opt.degrees, "--from");
  double speed = opt.speed_pct / 100.0;
  motion::Trajectory traj;
  if (lin) {
    const std::vector<double> angles =
        radians_from({opt.values[3], opt.values[4], opt.values[5]}, opt.degrees, "the pose");
    Pose target = Pose::Identity();
    target.translation() = Eigen::Vector3d(opt.values[0], opt.values[1], opt.values[2]);
    target.linear() = kinematics::rotation_from_rpy(angles[0], angles[1], angles[2]);
    const config::ToolBase frames = selected_frames(opt.frames, robot);
    target = config::tcp_in_robot(frames, target);
    motion::LinLimits limits;
    if (opt.tcp_speed_m_s > 0.0 || opt.tcp_turn_speed_rad_s > 0.0) {
      // A TCP speed replaces the percentage: the path's limits, the joints' limits still apply.
      speed = 1.0;
      if (opt.tcp_speed_m_s > 0.0) {
        limits.velocity_m_s = opt.tcp_speed_m_s;
      }
      if (opt.tcp_turn_speed_rad_s > 0.0) {
        limits.angular_velocity_rad_s = opt.tcp_turn_speed_rad_s;
      }
    }
    const char* name = circ ? "circ" : "lin";
    const motion::LinPlan plan =
        circ ? motion::plan_circ(
                   model, from,
                   frames.base_in_robot * Eigen::Vector3d(opt.via[0], opt.via[1], opt.via[2]),
                   target, speed, opt.period_s, limits, frames.tcp_in_gripper)
             : motion::plan_lin(model, from, target, speed, opt.period_s, limits,
                                frames.tcp_in_gripper);
    if (plan.status != motion::PlanStatus::ok) {
      std::fprintf(stderr, "kr210ctl plan %s: refused (%s): %s\n", name,
                   motion::to_string(plan.status), plan.reason.c_str());
      return kExitFailure;
    }
    if (plan.speed_reduced) {
      std::fprintf(stderr, "kr210ctl plan %s: speed reduced to %.1f %% to keep joint limits\n",
                   name, 100.0 * plan.speed_fraction_used);
    }
    traj = plan.trajectory;
  } else {
    motion::JointState start;
    start.q = from;
    const JointVector target = joints_from(opt.values, opt.degrees, "target");
    check_joint_limits(model, target, opt.degrees, "target");
    const motion::PlanStatus status = motion::plan_ptp(model.limits, start, target, speed, traj);
    if (status != motion::PlanStatus::ok) {
      std::string why = motion::to_string(status);
      for (int i = 0; i < 6; ++i) {
        const auto& l = model.limits;
        for (const auto& [name, q] :
             {std::pair{"target", target[i]}, std::pair{"--from", from[i]}}) {
          if (q < l.lower_rad[i] || q > l.upper_rad[i]) {
            char buffer[160];
            std::snprintf(buffer, sizeof buffer, ": %s joint %d = %.4f rad outside [%.4f, %.4f]",
                          name, i + 1, q, l.lower_rad[i], l.upper_rad[i]);
            why += buffer;
          }
        }
      }
      std::fprintf(stderr, "kr210ctl plan ptp: refused (%s)\n", why.c_str());
      return kExitFailure;
    }
  }
  if (const auto check = make_scene_check(opt.scene, robot)) {
    const control::Carry open = control::carry_at_opening(
        robot, robot.gripper.gap_at_zero_m - 2.0 * robot.gripper.open_command_m);
    if (const auto hit = check->check_path(traj, open, control::StartWithin::may_leave)) {
      std::fprintf(stderr, "kr210ctl plan %s: refused: %s\n",
                   !lin ? "ptp" : (opt.via.empty() ? "lin" : "circ"), hit->describe().c_str());
      return kExitFailure;
    }
  }
  print_csv(traj, opt.period_s);
  return kExitOk;
}

void add_common(CLI::App& app, PlanOptions& opt) {
  app.add_option("--from", opt.from,
                 "start joints Q1..Q6 [rad, or deg with --deg] at rest (default all zero)")
      ->expected(6)
      ->check(joint_value());
  app.add_flag("--deg", opt.degrees, "joint values and angles in degrees");
  add_speed(app, opt.speed_pct);
  app.add_option("--period", opt.period_s, "sample period [s]")
      ->check(real_in(kMinPeriodS, 1.0, "s"))
      ->capture_default_str();
  app.add_option("--config", opt.config, "robot configuration file")->capture_default_str();
  add_scene_option(app, opt.scene);
}

/// The options of lin and circ only: frames and the TCP speed.
void add_cartesian(CLI::App& app, PlanOptions& opt) {
  add_frame_options(app, opt.frames);
  const motion::LinLimits most;
  CLI::Option* tcp = app.add_option("--tcp-speed", opt.tcp_speed_m_s,
                                    "TCP speed [m/s] (instead of --speed; joint limits still "
                                    "apply)")
                         ->check(real_in(1e-4, most.velocity_m_s, "m/s"));
  CLI::Option* turn = app.add_option("--tcp-turn-speed", opt.tcp_turn_speed_rad_s,
                                     "orientation speed [rad/s] (instead of --speed)")
                          ->check(real_in(1e-4, most.angular_velocity_rad_s, "rad/s"));
  if (CLI::Option* percent = app.get_option_no_throw("--speed")) {
    tcp->excludes(percent);
    turn->excludes(percent);
  }
}

const Registrar cmd_plan_registrar{
    "plan", "plan a PTP, LIN or CIRC motion and print it as CSV (t,q1..q6,qd1..qd6,qdd1..qdd6)",
    [](CLI::App& app) -> Runner {
      app.require_subcommand(1);
      auto ptp = std::make_shared<PlanOptions>();
      auto lin = std::make_shared<PlanOptions>();
      CLI::App* ptp_app = app.add_subcommand("ptp", "jerk-limited synchronised joint move");
      add_numbers(*ptp_app, "joints", ptp->values, 6, "target Q1..Q6 [rad, or deg with --deg]");
      add_common(*ptp_app, *ptp);
      CLI::App* lin_app = app.add_subcommand("lin", "straight-line Cartesian move");
      add_numbers(*lin_app, "pose", lin->values, 6,
                  "target X Y Z [m] ROLL PITCH YAW [rad, or deg with --deg]");
      add_common(*lin_app, *lin);
      add_cartesian(*lin_app, *lin);
      auto circ = std::make_shared<PlanOptions>();
      CLI::App* circ_app = app.add_subcommand(
          "circ", "circular Cartesian move through an auxiliary point (KRL CIRC)");
      // One positional of 9 (CLI11 gives every number to the first of two vector positionals).
      add_numbers(*circ_app, "via_and_pose", circ->via, 9,
                  "auxiliary point VX VY VZ [m] on the arc, then the end pose X Y Z [m] ROLL "
                  "PITCH YAW [rad, or deg with --deg]");
      add_common(*circ_app, *circ);
      add_cartesian(*circ_app, *circ);
      return [ptp, lin, circ, ptp_app, lin_app] {
        if (ptp_app->parsed()) {
          return run_plan(*ptp, false);
        }
        if (lin_app->parsed()) {
          return run_plan(*lin, true);
        }
        circ->values.assign(circ->via.begin() + 3, circ->via.end());
        circ->via.resize(3);
        return run_plan(*circ, true);
      };
    }};

}  // namespace
}  // namespace kr210::cli
