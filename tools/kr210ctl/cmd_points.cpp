// kr210ctl points: taught points in a points file (config/points.hpp, docs/programming.md).
//
//   kr210ctl points save NAME [--joints Q1..Q6 [--deg]] [--backend B] [--file F] [--tool T]
//                             [--base B] [--frames FILE] [--config FILE] [--controller FILE]
//                             [--can-config FILE] [--json]
//       Saves the current measured joints of the backend (brought up, read, brought down again:
//       the drives are left disabled), or --joints, under NAME with the pose of --tool's TCP in
//       --base. A point of that name is replaced (the output says so).
//   kr210ctl points list [--file F] [--json]
//   kr210ctl points show NAME [--file F] [--deg] [--json]
//
// --file defaults to ./points.yaml. --json: save and show print the point
//   {"name":..,"joints":[6],"tool":..,"base":..,"position":[3],"rpy":[3],"replaced":bool}
// (joints and angles in rad; "replaced" from save only), list {"points":[those]}.
// Exit status: 0; 1 the backend failed or NAME is not in the file (show); 2 bad arguments, a bad
// points, frames or robot file.
#include "backend_registry.hpp"
#include "cli_util.hpp"
#include "command.hpp"
#include "frames_cli.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/points.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/fail_safe.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

namespace kr210::cli {
namespace {

struct PointsOptions {
  std::string name;
  std::string file = "points.yaml";
  std::vector<double> joints;
  bool degrees = false;
  bool json = false;
  std::string backend;
  std::string controller_path;
  std::string can_path;
  std::string robot_path;
  FrameOptions frames;
};

Json taught_point_json(const config::TaughtPoint& p) {
  return Json{{"name", p.name},
              {"joints", json_array(p.joints_rad)},
              {"tool", p.tool},
              {"base", p.base},
              {"position", json_array(Eigen::Vector3d(p.pose.translation()))},
              {"rpy", json_array(kinematics::rpy_from_rotation(p.pose.linear()))}};
}

void print_taught_point(const config::TaughtPoint& p, bool degrees) {
  const char* unit = degrees ? "deg" : "rad";
  std::printf("%s\n  joints [%s]:", p.name.c_str(), unit);
  for (int i = 0; i < kinematics::kNumJoints; ++i) {
    std::printf(" %.6f", tidy(degrees ? kinematics::rad_to_deg(p.joints_rad[i]) : p.joints_rad[i]));
  }
  const Eigen::Vector3d x = p.pose.translation();
  const Eigen::Vector3d rpy = kinematics::rpy_from_rotation(p.pose.linear());
  std::printf("\n  tool %s in base %s: xyz [m] %.6f %.6f %.6f  rpy [%s] %.6f %.6f %.6f\n",
              p.tool.c_str(), p.base.c_str(), tidy(x.x()), tidy(x.y()), tidy(x.z()), unit,
              tidy(degrees ? kinematics::rad_to_deg(rpy.x()) : rpy.x()),
              tidy(degrees ? kinematics::rad_to_deg(rpy.y()) : rpy.y()),
              tidy(degrees ? kinematics::rad_to_deg(rpy.z()) : rpy.z()));
}

/// The measured joints of the backend: brought up, read, and brought down with the drives
/// disabled (Controller::shutdown: a controlled stop of an arm that never moved).
kinematics::JointVector measured_joints(const PointsOptions& opt,
                                        const config::RobotConfig& robot) {
  config::ControllerConfig cfg = config::load_controller(opt.controller_path);
  if (!opt.backend.empty()) {
    cfg.backend = opt.backend;
  }
  cfg.telemetry.enabled = false;
  // The drive bus runs in real time; the others are read on the caller's thread.
  const bool realtime = cfg.backend == "can" || cfg.backend == "rsi";
  BackendContext context;
  context.robot = &robot;
  context.clock = realtime ? ClockMode::realtime : ClockMode::stepped;
  context.period_s = cfg.period_s();
  context.scene_path = config::default_scene_path();
  context.can_path = opt.can_path;
  // A crash: the drives are stopped (control/fail_safe.hpp: the Controller arms its backend).
  control::install_fail_safe();
  auto hw = make_backend(cfg.backend, context);
  control::Controller controller(robot, cfg, *hw);
  controller.configure();
  controller.activate();
  if (realtime) {
    controller.start_realtime();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } else {
    for (int i = 0; i < 10; ++i) {
      (void)controller.step();
    }
  }
  const control::ControllerStatus status = controller.status();
  controller.shutdown();
  if (status.fault.latched()) {
    throw std::runtime_error(std::string("the backend faulted while reading: ") +
                             status.fault.message.data());
  }
  return status.q;
}

int run_points_save(const PointsOptions& opt) {
  config::check_point_name(opt.name);
  const config::RobotConfig robot = config::load_robot(opt.robot_path);
  const config::ToolBase frames = selected_frames(opt.frames, robot);
  std::vector<config::TaughtPoint> points = config::load_points(opt.file);
  kinematics::JointVector q;
  if (!opt.joints.empty()) {
    q = joints_from(opt.joints, opt.degrees, "--joints");
    check_joint_limits(robot.model, q, opt.degrees, "--joints");
  } else {
    q = measured_joints(opt, robot);
  }
  config::TaughtPoint point;
  point.name = opt.name;
  point.joints_rad = q;
  point.tool = opt.frames.tool;
  point.base = opt.frames.base;
  point.pose = config::tcp_in_base(frames, kinematics::forward(robot.model, q));
  bool replaced = false;
  for (config::TaughtPoint& p : points) {
    if (p.name == opt.name) {
      p = point;
      replaced = true;
    }
  }
  if (!replaced) {
    if (points.size() >= config::kMaxPoints) {
      throw UsageError(opt.file + " holds " + std::to_string(points.size()) +
                       " points, the most a points file may");
    }
    points.push_back(point);
  }
  config::save_points(opt.file, points);
  if (opt.json) {
    Json out = taught_point_json(point);
    out["replaced"] = replaced;
    print_json(out);
  } else {
    std::printf("%s %s in %s\n", replaced ? "replaced" : "saved", opt.name.c_str(),
                opt.file.c_str());
    print_taught_point(point, opt.degrees);
  }
  return kExitOk;
}

int run_points_list(const PointsOptions& opt) {
  const std::vector<config::TaughtPoint> points = config::load_points(opt.file);
  if (opt.json) {
    Json list = Json::array();
    for (const config::TaughtPoint& p : points) {
      list.push_back(taught_point_json(p));
    }
    print_json(Json{{"points", std::move(list)}});
    return kExitOk;
  }
  if (points.empty()) {
    std::printf("no points in %s\n", opt.file.c_str());
  }
  for (const config::TaughtPoint& p : points) {
    print_taught_point(p, opt.degrees);
  }
  return kExitOk;
}

int run_points_show(const PointsOptions& opt) {
  for (const config::TaughtPoint& p : config::load_points(opt.file)) {
    if (p.name == opt.name) {
      if (opt.json) {
        print_json(taught_point_json(p));
      } else {
        print_taught_point(p, opt.degrees);
      }
      return kExitOk;
    }
  }
  std::fprintf(stderr, "kr210ctl points show: no point '%s' in %s\n", opt.name.c_str(),
               opt.file.c_str());
  if (opt.json) {
    print_json(Json{{"error", "no point '" + opt.name + "' in " + opt.file},
                    {"exit_status", kExitFailure}});
  }
  return kExitFailure;
}

void add_points_common(CLI::App& app, PointsOptions& opt) {
  app.add_option("--file", opt.file, "points file")->capture_default_str();
  app.add_flag("--json", opt.json, "one JSON object on stdout");
  app.add_flag("--deg", opt.degrees, "joint values and angles in degrees");
}

const Registrar cmd_points_registrar{
    "points", "taught points: save the current pose under a name, list, show",
    [](CLI::App& app) -> Runner {
      app.require_subcommand(1);
      auto save = std::make_shared<PointsOptions>();
      auto list = std::make_shared<PointsOptions>();
      auto show = std::make_shared<PointsOptions>();
      CLI::App* save_app =
          app.add_subcommand("save", "save the backend's measured joints (or --joints) as NAME");
      save_app->add_option("name", save->name, "point name")->required();
      add_points_common(*save_app, *save);
      save_app->add_option("--joints", save->joints, "Q1..Q6 instead of the measured joints")
          ->expected(6)
          ->check(joint_value());
      save->controller_path = config::default_controller_path();
      save_app->add_option("--backend", save->backend,
                           "sim | can | loopback (default: the config's)");
      save_app->add_option("--controller", save->controller_path, "controller file")
          ->capture_default_str();
      add_robot_config(*save_app, save->robot_path);
      add_can_config(*save_app, save->can_path);
      add_frame_options(*save_app, save->frames);
      CLI::App* list_app = app.add_subcommand("list", "list the points of the file");
      add_points_common(*list_app, *list);
      CLI::App* show_app = app.add_subcommand("show", "show one point");
      show_app->add_option("name", show->name, "point name")->required();
      add_points_common(*show_app, *show);
      return [save, list, show, save_app, list_app] {
        return save_app->parsed()   ? run_points_save(*save)
               : list_app->parsed() ? run_points_list(*list)
                                    : run_points_show(*show);
      };
    }};

}  // namespace
}  // namespace kr210::cli
