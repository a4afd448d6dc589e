// kr210ctl run [--backend NAME] [--controller FILE] [--joints Q1..Q6 [--deg|--kuka]] [--speed PCT]
//              [--repeat N] [--clock stepped|realtime] [--telemetry FILE] [--histogram] [--json]
//
// A generic run of the controller: PTP to the joint target and back to where the arm started, N
// times (0 = until SIGINT/SIGTERM), on the chosen backend. SIGINT/SIGTERM make a controlled stop
// (jerk-limited, from the last command), then deactivate, finish the telemetry file and exit 0.
// Units as everywhere: joints in radians (--deg for degrees), speed override in percent (1..100).
// Old spellings kept with their old meaning: --target Q1..Q6 is in degrees, as it always was
// (with --rad: radians), and says so on stderr; --stepped (= --clock stepped); --rad with --joints
// is a no-op (radians are the default). A joint outside its limits is refused before any backend is
// brought up, naming the joint, its limits and, when the value looks like degrees, --deg.
// Telemetry only with --telemetry FILE (the controller file's telemetry setting is not used).
// At the end it prints a short statistics summary (--histogram: the full table) and
//   run: cycles N telemetry_rows N ...
// (--json: {"cycles":N,"telemetry_rows":N,"telemetry_dropped":N,"signal":S,"fault":"none",
//  "at_rest":true,"q_cmd":[..],"stats":{..},"telemetry":path|null,"telemetry_error":s|null,
//  "speed_percent":..,"clock":"stepped"|"realtime","backend":name,"refused":s|null}).
// Every PTP is checked over its whole path against the scene before it is submitted (--scene FILE,
// default config/scene.yaml; the check of pick-and-place: collision model, task.clearance): a path
// too close is refused, naming the part, the object and where along the path, and the run ends
// there ("refused" in --json). --no-scene: the bare arm.
// Exit 0; 1 if a fault was latched, a move was refused, the telemetry could not be written or the
// backend failed; 2 on bad arguments or configuration.
#include "backend_registry.hpp"
#include "cli_util.hpp"
#include "command.hpp"
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/fail_safe.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kuka_axes.hpp"
#include "scene_option.hpp"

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
  std::vector<double> joints = {0.5236, 0.1745, -0.3491, 0.7854, 0.5236, 1.0472};
  bool degrees = false;
  bool kuka = false;               // --joints are KUKA axis angles A1..A6 [deg]
  std::vector<double> old_target;  // --target: the old spelling, degrees unless --rad
  bool rad = false;                // --target in radians; a no-op with --joints
  double speed_pct = 50.0;
  int repeat = 1;
  bool stepped = false;  // deprecated alias of --clock stepped
  std::string clock;     // empty: realtime, or stepped with --stepped
  std::string telemetry;
  bool histogram = false;
  bool json = false;
  SceneOption scene;
};

int run_run(const RunOptions& opt) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("run"));
  if (opt.stepped && opt.clock == "realtime") {
    throw UsageError("--stepped and --clock realtime contradict each other");
  }
  if (opt.rad && opt.degrees) {
    throw UsageError("--rad and --deg contradict each other (--rad is the default)");
  }
  const bool stepped = opt.stepped || opt.clock == "stepped";
  if (opt.speed_pct == 1.0) {
    std::fprintf(stderr,
                 "kr210ctl run: warning: --speed is in percent: 1 means 1 %% (for full speed "
                 "write --speed 100)\n");
  }
  const config::RobotConfig robot = config::load_robot(opt.robot_path);
  config::ControllerConfig cfg = config::load_controller(opt.controller_path);
  if (!opt.backend.empty()) {
    cfg.backend = opt.backend;
  }
  cfg.rate_hz = backend_rate_hz(cfg.backend, cfg.rate_hz);  // rsi: the KRC's cycle
  cfg.telemetry.enabled = !opt.telemetry.empty();
  if (cfg.telemetry.enabled) {
    cfg.telemetry.path = opt.telemetry;
    check_writable(opt.telemetry, "--telemetry");
  }
  // Everything about the input is checked before a backend exists. --target keeps the unit it
  // always had (degrees; --rad for radians): a silent change to radians would turn J1 by 57 deg
  // where the user meant 1 deg.
  const bool old_spelling = !opt.old_target.empty();
  if (opt.kuka && (opt.degrees || opt.rad || old_spelling)) {
    throw UsageError(
        "--kuka values are KUKA axis angles in degrees: not with --deg, --rad or --target");
  }
  const bool degrees = old_spelling ? !opt.rad : opt.degrees;
  const std::string joints_name = old_spelling ? "--target" : "--joints";
  if (old_spelling) {
    std::fprintf(stderr,
                 "kr210ctl run: warning: --target is the old spelling and keeps its old unit: "
                 "%s (write --joints Q1..Q6 in radians, or --joints Q1..Q6 --deg)\n",
                 degrees ? "degrees" : "radians, as --rad says");
  }
  const kinematics::JointVector target =
      opt.kuka ? joints_from_kuka(opt.joints, "--joints")
               : joints_from(old_spelling ? opt.old_target : opt.joints, degrees, joints_name);
  check_joint_limits(robot.model, target, degrees || opt.kuka, joints_name);
  const double speed = opt.speed_pct / 100.0;
  const std::unique_ptr<control::SceneCheck> scene_check = make_scene_check(opt.scene, robot);
  std::string refused;
  if ((cfg.backend == "can" || cfg.backend == "rsi") && stepped) {
    throw UsageError("--backend " + cfg.backend +
                     " needs --clock realtime: the drives (or the KR C4) run in real time");
  }

  BackendContext context;
  context.robot = &robot;
  context.clock = stepped ? ClockMode::stepped : ClockMode::realtime;
  context.period_s = cfg.period_s();
  context.scene_path = opt.scene.path.empty() ? config::default_scene_path() : opt.scene.path;
  context.can_path = opt.can_path;
  // SIGINT/SIGTERM/SIGHUP: controlled stop; SIGPIPE ignored; a crash: the drives are stopped
  // (control/fail_safe.hpp: the Controller arms its backend).
  control::install_fail_safe();
  auto hw = make_backend(cfg.backend, context);

  control::Controller controller(robot, cfg, *hw);
  controller.configure();
  controller.activate();
  const kinematics::JointVector origin = controller.status().q_cmd;
  if (!stepped) {
    controller.start_realtime();
  }
  spdlog::info("run: {} backend, {:.0f} Hz, {} clock, telemetry {}", cfg.backend, cfg.rate_hz,
               stepped ? "stepped" : "realtime",
               cfg.telemetry.enabled ? cfg.telemetry.path : std::string("off"));

  int moves_left = opt.repeat == 0 ? -1 : 2 * opt.repeat;
  bool to_target = true;
  std::uint64_t waiting_for = 0;
  while (control::stop_signal_received() == 0) {
    if (stepped) {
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
        control::plan_ptp(robot.model.limits, start, to_target ? target : origin, speed, move);
    if (planned != control::PlanStatus::ok) {
      // The target was checked before the run: this is the planner failing on good input.
      throw std::runtime_error(std::string("cannot plan the PTP: ") + control::to_string(planned));
    }
    if (scene_check) {
      if (const auto hit =
              scene_check->check_path(move, control::carry_at_opening(robot, s.gripper.opening_m),
                                      control::StartWithin::may_leave)) {
        refused = hit->describe();
        spdlog::error("run: PTP refused before it moved: {}", refused);
        break;
      }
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
  const std::string telemetry_error = controller.telemetry_error();
  const bool failed = s.fault.latched() || !telemetry_error.empty() || !refused.empty();
  if (opt.json) {
    Json out = {
        {"cycles", stats.cycles},
        {"telemetry_rows", rows},
        {"telemetry_dropped", stats.telemetry_dropped},
        {"signal", signal},
        {"fault", control::to_string(s.fault.reason)},
        {"at_rest", s.at_rest() && s.qd_cmd.isZero(0.0)},
        {"q_cmd", json_array(s.q_cmd)},
        {"stats", stats_json(stats)},
        {"telemetry", cfg.telemetry.enabled ? Json(cfg.telemetry.path) : Json(nullptr)},
        {"telemetry_error", telemetry_error.empty() ? Json(nullptr) : Json(telemetry_error)},
        {"speed_percent", opt.speed_pct},
        {"clock", stepped ? "stepped" : "realtime"},
        {"backend", cfg.backend},
        {"refused", refused.empty() ? Json(nullptr) : Json(refused)}};
    if (opt.kuka) {
      out["q_cmd_kuka_deg"] = kuka_from_joints(s.q_cmd);
    }
    if (s.fault.latched()) {
      out["fault_message"] = s.fault.message.data();
    }
    print_json(out);
  } else {
    std::printf("%s", opt.histogram ? stats.to_text().c_str() : stats_summary(stats).c_str());
    std::printf("run: cycles %llu telemetry_rows %llu signal %d fault %s\n",
                static_cast<unsigned long long>(stats.cycles),
                static_cast<unsigned long long>(rows), signal, control::to_string(s.fault.reason));
    if (s.fault.latched()) {
      std::printf("fault: %s\n", s.fault.message.data());
    }
    if (!refused.empty()) {
      std::printf("refused: %s\n", refused.c_str());
    }
  }
  if (!telemetry_error.empty()) {
    std::fprintf(stderr, "kr210ctl run: %s: the run's telemetry is incomplete\n",
                 telemetry_error.c_str());
  }
  return failed ? kExitFailure : kExitOk;
}

const Registrar cmd_run_registrar(
    "run",
    "run PTP moves on a backend (telemetry with --telemetry FILE); SIGINT/SIGTERM stop it cleanly",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<RunOptions>();
      opt->controller_path = config::default_controller_path();
      app.add_option("--backend", opt->backend,
                     "sim | can | loopback | rsi (default: the config's)");
      app.add_option("--controller", opt->controller_path, "controller file")
          ->capture_default_str();
      add_robot_config(app, opt->robot_path);
      add_can_config(app, opt->can_path);
      auto* joints =
          app.add_option("--joints", opt->joints, "six joint values [rad, or deg with --deg]")
              ->expected(6)
              ->check(joint_value())
              ->capture_default_str();
      app.add_option("--target", opt->old_target,
                     "old spelling of --joints, in its old unit: degrees (radians with --rad)")
          ->expected(6)
          ->check(joint_value())
          ->excludes(joints);
      auto* deg = app.add_flag("--deg", opt->degrees, "--joints in degrees");
      auto* rad = app.add_flag("--rad", opt->rad,
                               "--target in radians (with --joints a no-op: they are radians)");
      deg->excludes(rad);
      app.add_flag("--kuka", opt->kuka,
                   "--joints are KUKA axis angles A1..A6 [deg] as the smartPAD shows them (mapped "
                   "by rsi.yaml kuka_axes; --json adds q_cmd_kuka_deg)");
      add_speed(app, opt->speed_pct);
      app.add_option("--repeat", opt->repeat, "target-and-back moves (0 = until a signal)")
          ->check(integer_in(0, 1'000'000))
          ->capture_default_str();
      auto* clock = app.add_option("--clock", opt->clock,
                                   "stepped (no thread, simulated time) | realtime (default)")
                        ->check(CLI::IsMember({"stepped", "realtime"}));
      auto* stepped = app.add_flag("--stepped", opt->stepped, "old name of --clock stepped");
      stepped->excludes(clock);
      app.add_option("--telemetry", opt->telemetry, "write the per-cycle telemetry CSV here");
      app.add_flag("--histogram", opt->histogram,
                   "print the full statistics table with latency histograms");
      app.add_flag("--json", opt->json, "one JSON object on stdout");
      add_scene_option(app, opt->scene);
      return [opt] { return run_run(*opt); };
    });

}  // namespace
}  // namespace kr210::cli
