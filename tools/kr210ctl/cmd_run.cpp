// kr210ctl run [--backend NAME] [--controller FILE] [--target Q1..Q6 [--deg]] [--speed F]
//              [--repeat N] [--stepped] [--telemetry PATH] [--json]
//
// A generic run of the controller: PTP to the target and back to where the arm started, N times
// (0 = until SIGINT/SIGTERM), on the chosen backend, with per-cycle telemetry. SIGINT/SIGTERM
// make a controlled stop (jerk-limited, from the last command), then deactivate, finish the
// telemetry file and exit 0. At the end it prints the statistics and
//   run: cycles N telemetry_rows N ...
// (--json: {"cycles":N,"telemetry_rows":N,"signal":S,"fault":"none","at_rest":true,...}).
// Exit 0; 1 if a fault was latched; 2 on bad arguments or configuration.
#include "backend_registry.hpp"
#include "cli_util.hpp"
#include "command.hpp"
#include "fail_safe.hpp"
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/control/rt_setup.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <thread>

namespace kr210::cli {
namespace {

struct RunOptions {
  std::string backend;  // empty: from the controller file
  std::string controller_path;
  std::string can_path;  // empty: $KR210_CAN_CONFIG, else config/can.yaml
  std::string robot_path;
  std::vector<double> target = {30, 10, -20, 45, 30, 60};
  bool degrees = true;
  double speed = 0.5;
  int repeat = 1;
  bool stepped = false;
  std::string telemetry;
  bool json = false;
};

int run_run(const RunOptions& opt) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("run"));
  const config::RobotConfig robot = config::load_robot(opt.robot_path);
  config::ControllerConfig cfg = config::load_controller(opt.controller_path);
  if (!opt.backend.empty()) {
    cfg.backend = opt.backend;
  }
  if (!opt.telemetry.empty()) {
    cfg.telemetry.enabled = true;
    cfg.telemetry.path = opt.telemetry;
  }
  if (!(opt.speed > 0.0 && opt.speed <= 1.0)) {
    throw UsageError("--speed must be in (0, 1]");
  }
  const kinematics::JointVector target = joints_from(opt.target, opt.degrees, "--target");

  BackendContext context;
  context.robot = &robot;
  context.clock = opt.stepped ? ClockMode::stepped : ClockMode::realtime;
  context.period_s = cfg.period_s();
  context.scene_path = config::default_scene_path();
  context.can_path = opt.can_path;
  FailSafe fail_safe;  // SIGINT/SIGTERM: controlled stop; a crash: the drives are stopped
  auto hw = make_backend(cfg.backend, context);
  const FailSafe::Armed armed = fail_safe.arm(*hw);

  control::Controller controller(robot, cfg, *hw);
  controller.configure();
  controller.activate();
  const kinematics::JointVector origin = controller.status().q_cmd;
  if (!opt.stepped) {
    controller.start_realtime();
  }
  spdlog::info("run: {} backend, {:.0f} Hz, {} clock, telemetry {}", cfg.backend, cfg.rate_hz,
               opt.stepped ? "stepped" : "realtime",
               cfg.telemetry.enabled ? cfg.telemetry.path : std::string("off"));

  int moves_left = opt.repeat == 0 ? -1 : 2 * opt.repeat;
  bool to_target = true;
  std::uint64_t waiting_for = 0;
  while (control::stop_signal_received() == 0) {
    if (opt.stepped) {
      controller.step();
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const control::ControllerStatus s = controller.status();
    if (s.fault.latched()) {
      break;
    }
    control::Event event;
    while (controller.poll_event(event)) {
      spdlog::debug("run: {}", control::describe(event));
      if (event.kind == control::EventKind::motion_rejected && event.motion_id == waiting_for) {
        spdlog::error("run: {}", control::describe(event));
        waiting_for = 0;
        moves_left = 0;
      }
    }
    if (waiting_for != 0 && s.last_finished_id < waiting_for) {
      continue;
    }
    if (!s.at_rest()) {
      continue;
    }
    if (moves_left == 0) {
      break;
    }
    control::JointState start;
    start.q = s.q_cmd;
    control::Trajectory move;
    const control::PlanStatus planned =
        control::plan_ptp(robot.model.limits, start, to_target ? target : origin, opt.speed, move);
    if (planned != control::PlanStatus::ok) {
      throw UsageError(std::string("cannot plan the PTP: ") + control::to_string(planned));
    }
    const control::SubmitResult id = controller.submit(move);
    if (!id.ok()) {
      throw std::runtime_error(std::string("submit refused: ") + id.error);
    }
    waiting_for = id.id;
    to_target = !to_target;
    if (moves_left > 0) {
      --moves_left;
    }
  }
  const int signal = control::stop_signal_received();
  if (signal != 0) {
    spdlog::info("run: signal {}: controlled stop", signal);
  }
  controller.shutdown();  // controlled stop, stop the loop, deactivate, finish telemetry
  control::Event event;
  while (controller.poll_event(event)) {
    spdlog::debug("run: {}", control::describe(event));
  }
  const control::StatsReport stats = controller.statistics();
  const control::ControllerStatus s = controller.status();
  const std::uint64_t rows = controller.telemetry_rows_written();
  if (opt.json) {
    std::printf(
        "{\"cycles\":%llu,\"telemetry_rows\":%llu,\"telemetry_dropped\":%llu,\"signal\":%d,"
        "\"fault\":\"%s\",\"at_rest\":%s,\"q_cmd\":%s,\"stats\":%s}\n",
        static_cast<unsigned long long>(stats.cycles), static_cast<unsigned long long>(rows),
        static_cast<unsigned long long>(stats.telemetry_dropped), signal,
        control::to_string(s.fault.reason), json_bool(s.at_rest() && s.qd_cmd.isZero(0.0)),
        json_array(s.q_cmd).c_str(), stats.to_json().c_str());
  } else {
    std::printf("%s", stats.to_text().c_str());
    std::printf("run: cycles %llu telemetry_rows %llu signal %d fault %s\n",
                static_cast<unsigned long long>(stats.cycles),
                static_cast<unsigned long long>(rows), signal, control::to_string(s.fault.reason));
    if (s.fault.latched()) {
      std::printf("fault: %s\n", s.fault.message.data());
    }
  }
  return s.fault.latched() ? kExitFailure : kExitOk;
}

const Registrar cmd_run_registrar(
    "run", "run PTP moves on a backend with telemetry; SIGINT/SIGTERM stop it cleanly",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<RunOptions>();
      opt->controller_path = config::default_controller_path();
      app.add_option("--backend", opt->backend, "sim | can | loopback (default: the config's)");
      app.add_option("--controller", opt->controller_path, "controller file")
          ->capture_default_str();
      add_robot_config(app, opt->robot_path);
      add_can_config(app, opt->can_path);
      app.add_option("--target", opt->target, "six joint values (deg, or rad with --rad)")
          ->expected(6)
          ->capture_default_str();
      app.add_flag("--rad{false}", opt->degrees, "--target is in radians");
      app.add_option("--speed", opt->speed, "speed fraction (0, 1]")->capture_default_str();
      app.add_option("--repeat", opt->repeat, "target-and-back moves (0 = until a signal)")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
      app.add_flag("--stepped", opt->stepped, "stepped clock (no thread, simulated time)");
      app.add_option("--telemetry", opt->telemetry, "telemetry CSV (default: the config's)");
      app.add_flag("--json", opt->json, "one JSON object on stdout");
      return [opt] { return run_run(*opt); };
    });

}  // namespace
}  // namespace kr210::cli
