// kr210ctl program check FILE [--from Q1..Q6 [--deg]] [--points FILE] [--frames FILE]
//                              [--config FILE] [--period S] [--json]
//
// Plans a program file (docs/programming.md) step by step without moving anything: each PTP,
// LIN or CIRC from where the step before ended, with its tool, base and speed, every LIN/CIRC
// sample IK-checked as `plan lin` does. Prints one line per step (number, kind, planned duration)
// and the total; a refused step is reported with its number, kind, status and reason, and the
// steps after it are not checked (they would start from a pose the program never reaches).
// No blending yet: the total is that of separate moves, each starting and ending at rest.
// --json: {"ok":bool,"duration_s":T,"steps":[{"step":N,"kind":..,"duration_s":T|null,
//          "status":"ok"|..,"reason":..}],"unchecked_from":N|null}
// Exit status: 0 every step planned; 1 a step refused; 2 a bad program, points, frames or robot
// file, or a bad argument.
#include "cli_util.hpp"
#include "command.hpp"
#include "frames_cli.hpp"
#include "kr210/config/points.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/yaml_reader.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/motion/motion.hpp"

#include <cstdio>
#include <memory>
#include <optional>

namespace kr210::cli {
namespace {

struct ProgramOptions {
  std::string file;
  std::vector<double> from;
  bool degrees = false;
  std::string points_file = "points.yaml";
  FrameOptions frames;
  std::string config;
  double period_s = 1e-3;
  bool json = false;
};

/// What one step planned to.
struct ProgramStepResult {
  int step = 0;
  std::string kind;
  motion::PlanStatus status = motion::PlanStatus::ok;
  std::string reason;
  double duration_s = 0.0;
  kinematics::JointVector end_q = kinematics::JointVector::Zero();
};

kinematics::Pose program_pose(const config::YamlNode& step, const char* xyz_key,
                              const char* rpy_key) {
  const auto xyz = step[xyz_key].items(3);
  const auto rpy = step[rpy_key].items(3);
  kinematics::Pose pose = kinematics::Pose::Identity();
  double a[3];
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    pose.translation()[i] = xyz[k].as_double(-kImplausibleDistanceM, kImplausibleDistanceM);
    a[i] = rpy[k].as_double(-7.0, 7.0);
  }
  pose.linear() = kinematics::rotation_from_rpy(a[0], a[1], a[2]);
  return pose;
}

const config::TaughtPoint& program_point(const std::vector<config::TaughtPoint>& points,
                                         const config::YamlNode& node, const std::string& file) {
  const std::string name = node.as_string();
  for (const config::TaughtPoint& p : points) {
    if (p.name == name) {
      return p;
    }
  }
  node.fail("point '" + name + "'", "a point of " + file + " (kr210ctl points list)");
}

/// Plans one step from `q` (at rest). Throws ConfigError for a malformed step.
ProgramStepResult plan_program_step(const config::YamlNode& step, int number,
                                    const kinematics::JointVector& q, const ProgramOptions& opt,
                                    const config::RobotConfig& robot,
                                    const config::FramesConfig& frames,
                                    const std::vector<config::TaughtPoint>& points) {
  step.expect_keys({"move", "joints_rad", "point", "xyz_m", "rpy_rad", "via_m", "tool", "base",
                    "speed_pct", "tcp_speed_m_s"});
  ProgramStepResult r;
  r.step = number;
  r.kind = step["move"].as_choice({"ptp", "lin", "circ"});
  r.end_q = q;
  const double speed_pct = step.has("speed_pct") ? step["speed_pct"].as_double(1.0, 100.0) : 100.0;
  const kinematics::RobotModel& model = robot.model;
  const std::optional<config::YamlNode> point_node = step.get("point");
  const config::TaughtPoint* point =
      point_node ? &program_point(points, *point_node, opt.points_file) : nullptr;
  motion::Trajectory traj;
  if (r.kind == "ptp") {
    kinematics::JointVector target;
    if (point != nullptr) {
      target = point->joints_rad;
    } else {
      const auto items = step["joints_rad"].items(kinematics::kNumJoints);
      for (int i = 0; i < kinematics::kNumJoints; ++i) {
        target[i] = items[static_cast<std::size_t>(i)].as_double(-10.0, 10.0);
      }
    }
    motion::JointState start;
    start.q = q;
    motion::PtpOptions ptp;
    ptp.speed_fraction = speed_pct / 100.0;
    motion::PtpRefusal refusal;
    r.status = motion::plan_ptp(model.limits, start, target, ptp, traj, &refusal);
    if (r.status != motion::PlanStatus::ok) {
      r.reason = refusal.reason;
      if (refusal.joint >= 0) {
        r.reason += " (joint " + std::to_string(refusal.joint + 1) + ")";
      }
      return r;
    }
  } else {
    // A point's pose is of the point's tool in its base; otherwise the step's (or the default).
    const std::string tool = point != nullptr ? point->tool
                                              : (step.has("tool") ? step["tool"].as_string()
                                                                  : std::string(opt.frames.tool));
    const std::string base = point != nullptr ? point->base
                                              : (step.has("base") ? step["base"].as_string()
                                                                  : std::string(opt.frames.base));
    const config::ToolBase tb = config::select_frames(frames, robot, tool, base);
    const kinematics::Pose target = config::tcp_in_robot(
        tb, point != nullptr ? point->pose : program_pose(step, "xyz_m", "rpy_rad"));
    motion::LinLimits limits;
    double speed = speed_pct / 100.0;
    if (step.has("tcp_speed_m_s")) {
      limits.velocity_m_s = step["tcp_speed_m_s"].as_double(1e-4, limits.velocity_m_s);
      speed = 1.0;
    }
    motion::LinPlan plan;
    if (r.kind == "lin") {
      plan = motion::plan_lin(model, q, target, speed, opt.period_s, limits, tb.tcp_in_gripper);
    } else {
      const auto via = step["via_m"].items(3);
      const Eigen::Vector3d via_base(
          via[0].as_double(-kImplausibleDistanceM, kImplausibleDistanceM),
          via[1].as_double(-kImplausibleDistanceM, kImplausibleDistanceM),
          via[2].as_double(-kImplausibleDistanceM, kImplausibleDistanceM));
      plan = motion::plan_circ(model, q, tb.base_in_robot * via_base, target, speed, opt.period_s,
                               limits, tb.tcp_in_gripper);
    }
    r.status = plan.status;
    if (plan.status != motion::PlanStatus::ok) {
      r.reason = plan.reason;
      return r;
    }
    traj = std::move(plan.trajectory);
  }
  r.duration_s = traj.duration_s();
  r.end_q = traj.end_state().q;
  return r;
}

int run_program_check(const ProgramOptions& opt) {
  const config::RobotConfig robot = config::load_robot(opt.config);
  const config::FramesConfig frames = load_frame_options(opt.frames, robot);
  const std::vector<config::TaughtPoint> points = config::load_points(opt.points_file);
  kinematics::JointVector q = opt.from.empty() ? kinematics::JointVector::Zero()
                                               : joints_from(opt.from, opt.degrees, "--from");
  check_joint_limits(robot.model, q, opt.degrees, "--from");
  constexpr std::string_view kProgramKeys[] = {"program"};
  const config::YamlNode root = config::YamlNode::load_file(opt.file, kProgramKeys);
  root.expect_keys(kProgramKeys);
  const config::YamlNode program = root["program"];
  program.expect_keys({"steps"});
  const auto steps = program["steps"].items();
  std::vector<ProgramStepResult> results;
  std::optional<int> unchecked_from;
  double total_s = 0.0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const int number = static_cast<int>(i) + 1;
    ProgramStepResult r = plan_program_step(steps[i], number, q, opt, robot, frames, points);
    const bool ok = r.status == motion::PlanStatus::ok;
    total_s += r.duration_s;
    q = r.end_q;
    results.push_back(std::move(r));
    if (!ok) {
      if (i + 1 < steps.size()) {
        unchecked_from = number + 1;
      }
      break;
    }
  }
  const bool all_ok = results.size() == steps.size() && !unchecked_from &&
                      (results.empty() || results.back().status == motion::PlanStatus::ok);
  if (opt.json) {
    Json list = Json::array();
    for (const ProgramStepResult& r : results) {
      const bool ok = r.status == motion::PlanStatus::ok;
      list.push_back(Json{{"step", r.step},
                          {"kind", r.kind},
                          {"duration_s", ok ? Json(r.duration_s) : Json(nullptr)},
                          {"status", motion::to_string(r.status)},
                          {"reason", r.reason}});
    }
    print_json(Json{{"ok", all_ok},
                    {"duration_s", total_s},
                    {"steps", std::move(list)},
                    {"unchecked_from", unchecked_from ? Json(*unchecked_from) : Json(nullptr)}});
  } else {
    for (const ProgramStepResult& r : results) {
      if (r.status == motion::PlanStatus::ok) {
        std::printf("step %d %-4s %8.3f s\n", r.step, r.kind.c_str(), r.duration_s);
      } else {
        std::printf("step %d %-4s refused (%s): %s\n", r.step, r.kind.c_str(),
                    motion::to_string(r.status), r.reason.c_str());
      }
    }
    if (unchecked_from) {
      std::printf("steps %d..%zu not checked (they start where step %d would have ended)\n",
                  *unchecked_from, steps.size(), *unchecked_from - 1);
    }
    std::printf("%s: %zu steps, %.3f s of motion (separate moves, no blending)\n",
                all_ok ? "ok" : "refused", steps.size(), total_s);
  }
  return all_ok ? kExitOk : kExitFailure;
}

const Registrar cmd_program_registrar{
    "program", "programs of PTP/LIN/CIRC steps: `program check FILE` plans one without moving",
    [](CLI::App& app) -> Runner {
      app.require_subcommand(1);
      auto opt = std::make_shared<ProgramOptions>();
      CLI::App* check = app.add_subcommand(
          "check", "plan every step, report the duration and each refusal with its step number");
      check->add_option("file", opt->file, "program file (YAML)")->required();
      check->add_option("--from", opt->from, "start joints Q1..Q6 (default all zero)")
          ->expected(6)
          ->check(joint_value());
      check->add_flag("--deg", opt->degrees, "--from in degrees");
      check->add_option("--points", opt->points_file, "points file for `point:` steps")
          ->capture_default_str();
      check->add_option("--period", opt->period_s, "LIN/CIRC sample period [s]")
          ->check(real_in(1e-4, 1.0, "s"))
          ->capture_default_str();
      check->add_flag("--json", opt->json, "one JSON object on stdout");
      add_robot_config(*check, opt->config);
      add_frame_options(*check, opt->frames);
      return [opt] { return run_program_check(*opt); };
    }};

}  // namespace
}  // namespace kr210::cli
