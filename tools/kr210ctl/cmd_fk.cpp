// kr210ctl fk Q1 .. Q6 [--deg] [--json] [--config FILE] [--tool NAME] [--base NAME]
// [--frames FILE]: the gripper pose of a joint vector.
//
// Pose of gripper_link in base_link (URDF convention), or with --tool/--base of that tool's TCP in
// that base frame (config/frames.yaml). Text: position [m], roll-pitch-yaw (URDF
// fixed axes, R = Rz(yaw) Ry(pitch) Rx(roll)) in rad and deg, quaternion x y z w.
// --json prints exactly one object, angles in radians whatever --deg says:
//   {"position":[x,y,z],"rpy":[roll,pitch,yaw],"quaternion":[x,y,z,w]}
// A joint outside its limits is computed with a warning on stderr (naming --deg when the value
// looks like degrees). Exit status: 0, or 2 on bad arguments or a bad robot file.
#include "cli_util.hpp"
#include "command.hpp"
#include "frames_cli.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <cstdio>
#include <memory>

namespace kr210::cli {
namespace {

struct FkOptions {
  std::vector<double> joints;
  bool degrees = false;
  bool json = false;
  std::string config;
  FrameOptions frames;
};

int run_fk(const FkOptions& opt) {
  const kinematics::JointVector q = joints_from(opt.joints, opt.degrees, "joint");
  const config::RobotConfig robot = config::load_robot(opt.config);
  // FK is defined beyond the limits, so this is a warning; the likely mistake is a unit.
  if (const std::string problem = joint_limit_problem(robot.model, q, opt.degrees, "fk");
      !problem.empty()) {
    std::fprintf(stderr, "kr210ctl: warning: %s\n", problem.c_str());
  }
  const kinematics::Pose pose =
      config::tcp_in_base(selected_frames(opt.frames, robot), kinematics::forward(robot.model, q));
  const Eigen::Vector3d p = pose.translation().unaryExpr(&tidy);
  const Eigen::Vector3d rpy = kinematics::rpy_from_rotation(pose.linear()).unaryExpr(&tidy);
  Eigen::Quaterniond quat(pose.linear());
  if (quat.w() < 0.0) {
    quat.coeffs() = -quat.coeffs();  // one of the two signs, w >= 0
  }
  quat.coeffs() = quat.coeffs().unaryExpr(&tidy);
  if (opt.json) {
    print_json(Json{{"position", json_array(p)},
                    {"rpy", json_array(rpy)},
                    {"quaternion", json_array(quat.coeffs())}});
    return kExitOk;
  }
  if (opt.frames.tool == config::kDefaultTool && opt.frames.base == config::kDefaultBase) {
    std::printf("gripper_link in base_link (URDF)\n");
  } else {
    std::printf("tool %s in base %s\n", opt.frames.tool.c_str(), opt.frames.base.c_str());
  }
  std::printf("position [m]:      x %10.6f  y %10.6f  z %10.6f\n", p.x(), p.y(), p.z());
  std::printf("rpy [rad]:      roll %10.6f  pitch %10.6f  yaw %10.6f\n", rpy.x(), rpy.y(), rpy.z());
  std::printf("rpy [deg]:      roll %10.4f  pitch %10.4f  yaw %10.4f\n",
              kinematics::rad_to_deg(rpy.x()), kinematics::rad_to_deg(rpy.y()),
              kinematics::rad_to_deg(rpy.z()));
  std::printf("quaternion:        x %10.6f  y %10.6f  z %10.6f  w %10.6f\n", quat.x(), quat.y(),
              quat.z(), quat.w());
  return kExitOk;
}

const Registrar cmd_fk_registrar{
    "fk", "Forward kinematics: gripper pose of six joint values", [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<FkOptions>();
      add_numbers(app, "joints", opt->joints, kinematics::kNumJoints,
                  "Q1 .. Q6 [rad, or deg with --deg]");
      app.add_flag("--deg", opt->degrees, "joint values in degrees");
      app.add_flag("--json", opt->json, "one JSON object: position, rpy [rad], quaternion xyzw");
      add_robot_config(app, opt->config);
      add_frame_options(app, opt->frames);
      return [opt] { return run_fk(*opt); };
    }};

}  // namespace
}  // namespace kr210::cli
