// kr210ctl ik X Y Z ROLL PITCH YAW [--deg] [--seed Q1 .. Q6] [--json] [--config FILE]:
// every inverse-kinematics solution of a gripper pose.
//
// The pose is gripper_link in base_link (URDF), or with --tool/--base that tool's TCP in that base
// frame (config/frames.yaml): position [m], roll-pitch-yaw (URDF fixed axes,
// R = Rz(yaw) Ry(pitch) Rx(roll)) [rad, or deg with --deg; --deg also applies to --seed].
// Prints every candidate (geometric branches and in-limit +-2pi copies) with its flags and marks
// the within-limits one nearest the seed (default all zeros) by the robot file's weights.
// --json prints exactly one object, joint values in radians whatever --deg says:
//   {"status":"ok"|"unreachable"|"invalid_input",
//    "solutions":[{"q":[6 numbers],"within_limits":bool,"singular":bool}],
//    "best":index or null}
// Exit status: 0 when a within-limits solution exists; 1 when the pose is unreachable or every
// solution is outside the joint limits (after printing); 2 on bad arguments or a bad robot file,
// and for a position more than 100 m from the base (a unit mistake: the message says when it
// looks like millimetres).
#include "cli_util.hpp"
#include "command.hpp"
#include "frames_cli.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <cstdio>
#include <memory>
#include <numbers>
#include <optional>

namespace kr210::cli {
namespace {

struct IkOptions {
  std::vector<double> pose;
  std::vector<double> seed;
  bool degrees = false;
  bool json = false;
  std::string config;
  FrameOptions frames;
};

const char* status_name(kinematics::IkStatus status) {
  switch (status) {
    case kinematics::IkStatus::ok:
      return "ok";
    case kinematics::IkStatus::unreachable:
      return "unreachable";
    case kinematics::IkStatus::invalid_input:
      return "invalid_input";
  }
  return "invalid_input";
}

int run_ik(const IkOptions& opt) {
  if (opt.pose.size() != 6) {
    throw UsageError("the pose needs 6 values X Y Z ROLL PITCH YAW");
  }
  // The position is in metres; --deg converts the three angles only.
  const std::vector<double> position =
      radians_from({opt.pose[0], opt.pose[1], opt.pose[2]}, false, "pose");
  const std::vector<double> angles =
      radians_from({opt.pose[3], opt.pose[4], opt.pose[5]}, opt.degrees, "pose");
  const kinematics::JointVector seed = opt.seed.empty()
                                           ? kinematics::JointVector::Zero()
                                           : joints_from(opt.seed, opt.degrees, "--seed");
  check_position(Eigen::Vector3d(position[0], position[1], position[2]), "ik: the position");
  // Any angle is a rotation, so this is a warning; beyond a full turn the likely mistake is a
  // unit (90 rad of pitch was meant as 90 deg).
  for (int i = 0; i < 3 && !opt.degrees; ++i) {
    if (looks_like_degrees(angles[static_cast<std::size_t>(i)], -std::numbers::pi,
                           std::numbers::pi)) {
      std::fprintf(stderr,
                   "kr210ctl: warning: ik: %s = %g rad is more than a full turn; angles are "
                   "radians, and this looks like degrees: add --deg\n",
                   i == 0 ? "roll" : (i == 1 ? "pitch" : "yaw"),
                   angles[static_cast<std::size_t>(i)]);
    }
  }
  const config::RobotConfig robot = config::load_robot(opt.config);
  if (const std::string problem = joint_limit_problem(robot.model, seed, opt.degrees, "--seed");
      !opt.seed.empty() && !problem.empty()) {
    std::fprintf(stderr, "kr210ctl: warning: %s\n", problem.c_str());
  }

  kinematics::Pose target = kinematics::Pose::Identity();
  target.translation() = Eigen::Vector3d(position[0], position[1], position[2]);
  target.linear() = kinematics::rotation_from_rpy(angles[0], angles[1], angles[2]);
  auto result = std::make_unique<kinematics::IkResult>();
  target = config::gripper_target(selected_frames(opt.frames, robot), target);
  const kinematics::IkStatus status = kinematics::inverse(robot.model, target, seed, *result);
  const std::optional<int> best = kinematics::select_nearest(robot.model, *result, seed);

  if (opt.json) {
    Json solutions = Json::array();
    for (int i = 0; i < result->count; ++i) {
      const kinematics::IkSolution& s = result->solutions[static_cast<std::size_t>(i)];
      solutions.push_back(
          {{"q", json_array(s.q)}, {"within_limits", s.within_limits}, {"singular", s.singular}});
    }
    print_json(Json{{"status", status_name(status)},
                    {"solutions", std::move(solutions)},
                    {"best", best ? Json(*best) : Json(nullptr)}});
    return best ? kExitOk : kExitFailure;
  }

  std::printf("status: %s, %d candidate%s\n", status_name(status), result->count,
              result->count == 1 ? "" : "s");
  if (result->count > 0) {
    const char* unit = opt.degrees ? "deg" : "rad";
    std::printf("  #  %10s %10s %10s %10s %10s %10s  limits  singular\n", "q1", "q2", "q3", "q4",
                "q5", "q6");
    std::printf("     %10s %10s %10s %10s %10s %10s\n", unit, unit, unit, unit, unit, unit);
    for (int i = 0; i < result->count; ++i) {
      const kinematics::IkSolution& s = result->solutions[static_cast<std::size_t>(i)];
      std::printf("%3d ", i);
      for (int j = 0; j < kinematics::kNumJoints; ++j) {
        const double v = opt.degrees ? kinematics::rad_to_deg(s.q[j]) : s.q[j];
        std::printf(" %10.5f", tidy(v));
      }
      std::printf("  %-6s  %-8s%s\n", s.within_limits ? "in" : "OUT", s.singular ? "yes" : "no",
                  best && *best == i ? "  <- nearest the seed" : "");
    }
  }
  if (status == kinematics::IkStatus::unreachable) {
    std::printf("the pose is out of reach\n");
  } else if (status == kinematics::IkStatus::invalid_input) {
    std::printf("the pose is not a valid pose\n");
  } else if (!best) {
    std::printf("no solution within the joint limits\n");
  }
  return best ? kExitOk : kExitFailure;
}

const Registrar cmd_ik_registrar{
    "ik", "Inverse kinematics: every joint solution of a gripper pose, nearest the seed marked",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<IkOptions>();
      add_numbers(app, "pose", opt->pose, 6,
                  "X Y Z [m] ROLL PITCH YAW [rad, or deg with --deg] of gripper_link");
      app.add_option("--seed", opt->seed, "Q1 .. Q6: current joints (default 0)")
          ->expected(6)
          ->check(joint_value());
      app.add_flag("--deg", opt->degrees, "angles (pose and seed) in degrees");
      app.add_flag("--json", opt->json, "one JSON object: status, solutions, best");
      add_robot_config(app, opt->config);
      add_frame_options(app, opt->frames);
      return [opt] { return run_ik(*opt); };
    }};

}  // namespace
}  // namespace kr210::cli
