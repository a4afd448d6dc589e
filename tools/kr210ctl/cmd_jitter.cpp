// kr210ctl jitter [--rate HZ] [--duration S] [--priority P] [--cpu N] [--no-mlock] [--json]
//
// Runs the real control loop (realtime clock, loopback machine) with a real workload each cycle:
// IK of a moving target (all branches, nearest solution) on top of the loop's own trajectory
// sampling of PTP moves kept running back and forth. Prints wake-up latency and compute time
// statistics (min, p50, p99, p99.9, max, histogram) and the overruns.
// It reports what the real-time set-up granted (read back from the control thread), not what
// was asked: "SCHED_FIFO 80" only when the thread runs at SCHED_FIFO 80.
// --json prints one line:
//   {"cycles":N,"overruns":N,"wakeup_latency_us":{"min":..,"p50":..,"p99":..,"p999":..,"max":..,
//    "mean":..},"compute_us":{same keys},...,"rate_hz":..,"priority":granted (0 under
//    SCHED_OTHER),"priority_requested":..,"policy":"SCHED_FIFO"|"SCHED_OTHER"|..,
//    "sched_fifo_granted":bool,"realtime_setup":[{"step","requested","granted","detail"}],
//    "ik_solved":N,"fault":..}
// Logs go to stderr. SIGINT/SIGTERM end the run early (statistics still printed). Exit 0, 1 if the
// loop latched a fault, 2 on bad arguments.
#include "backend_registry.hpp"
#include "cli_util.hpp"
#include "command.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include <sched.h>

namespace kr210::cli {
namespace {

struct JitterOptions {
  double rate_hz = 1000.0;
  double duration_s = 10.0;
  int priority = 80;
  int cpu = -1;
  bool no_mlock = false;
  bool json = false;
  std::string robot_path;
  std::string telemetry;
};

/// The per-cycle workload: IK of a target circling (r = 5 cm, 1 Hz) around a fixed pose.
class MovingTargetIk final : public control::CycleHook {
 public:
  explicit MovingTargetIk(const kinematics::RobotModel& model) : model_(model), solver_(model) {
    kinematics::JointVector q;
    q << 0.3, 0.2, -0.3, 0.4, 0.6, 0.2;
    centre_ = kinematics::forward(model_, q);
  }
  void on_cycle(double t_s, const hal::JointState& /*measured*/,
                control::JointState& setpoint) noexcept override {
    kinematics::Pose target = centre_;
    const double angle = 2.0 * M_PI * t_s;
    target.translation() += Eigen::Vector3d(0.05 * std::cos(angle), 0.05 * std::sin(angle), 0.0);
    if (solver_.solve(target, setpoint.q, result_) == kinematics::IkStatus::ok &&
        kinematics::select_nearest(model_, result_, setpoint.q).has_value()) {
      solved_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  [[nodiscard]] std::uint64_t solved() const noexcept { return solved_.load(); }

 private:
  const kinematics::RobotModel& model_;
  const kinematics::InverseKinematics solver_;
  kinematics::Pose centre_;
  kinematics::IkResult result_{};
  std::atomic<std::uint64_t> solved_{0};
};

const char* policy_name(int policy) {
  switch (policy) {
    case SCHED_FIFO:
      return "SCHED_FIFO";
    case SCHED_RR:
      return "SCHED_RR";
    case SCHED_OTHER:
      return "SCHED_OTHER";
    case SCHED_BATCH:
      return "SCHED_BATCH";
    case SCHED_IDLE:
      return "SCHED_IDLE";
    default:
      return "unknown";
  }
}

int run_jitter(const JitterOptions& opt) {
  // The validators refuse NaN and out-of-range values; this guards the loop itself.
  if (!(opt.duration_s > 0.0) || !(opt.rate_hz >= 100.0 && opt.rate_hz <= 4000.0)) {
    throw UsageError("--duration must be > 0 s and --rate within [100, 4000] Hz");
  }
  if (!opt.telemetry.empty()) {
    check_writable(opt.telemetry, "--telemetry");
  }
  spdlog::set_default_logger(spdlog::stderr_color_mt("jitter"));
  const config::RobotConfig robot = config::load_robot(opt.robot_path);
  config::ControllerConfig cfg;
  cfg.backend = "loopback";
  cfg.rate_hz = opt.rate_hz;
  cfg.realtime.fifo_priority = opt.priority;
  cfg.realtime.cpu = opt.cpu;
  cfg.realtime.lock_memory = !opt.no_mlock;
  cfg.overrun.max_consecutive = 1'000'000;  // measure, do not stop
  cfg.telemetry.enabled = !opt.telemetry.empty();
  cfg.telemetry.path = opt.telemetry;

  BackendContext context;
  context.robot = &robot;
  context.clock = ClockMode::realtime;
  context.period_s = cfg.period_s();
  auto hw = make_backend("loopback", context);
  control::Controller controller(robot, cfg, *hw);
  MovingTargetIk workload(robot.model);
  controller.set_cycle_hook(&workload);
  control::install_stop_signal_handlers();
  controller.configure();
  controller.activate();
  controller.start_realtime();

  kinematics::JointVector a;
  a << -0.6, 0.1, -0.4, -0.8, 0.5, -1.0;
  kinematics::JointVector b;
  b << 0.6, 0.4, 0.1, 0.8, -0.5, 1.0;
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(opt.duration_s);
  while (std::chrono::steady_clock::now() < until && control::stop_signal_received() == 0) {
    const control::ControllerStatus s = controller.status();
    if (s.fault.latched()) {
      break;
    }
    if (s.at_rest() && s.last_finished_id == s.motion_id) {
      control::JointState start;
      start.q = s.q_cmd;
      control::Trajectory move;
      const kinematics::JointVector& goal = (s.q_cmd - b).norm() < 1e-6 ? a : b;
      if (control::plan_ptp(robot.model.limits, start, goal, 1.0, move) ==
          control::PlanStatus::ok) {
        (void)controller.submit(move);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // The statistics of the --duration asked for: taken before shutdown, whose controlled stop of
  // the move under way ran on for 0.4 s more (1400 cycles were reported for a 1 s run at 1 kHz).
  const control::StatsReport stats = controller.statistics();
  controller.shutdown();
  const control::FaultInfo fault = controller.status().fault;
  const control::RealtimeGranted granted = controller.realtime_granted();
  const bool fifo = granted.known && granted.policy == SCHED_FIFO;
  const std::string telemetry_error = controller.telemetry_error();
  if (!telemetry_error.empty()) {
    std::fprintf(stderr, "kr210ctl jitter: %s\n", telemetry_error.c_str());
  }
  std::string refused;  // the requested steps that were refused, with why
  for (const auto& step : granted.steps) {
    if (step.requested && !step.granted) {
      refused += (refused.empty() ? "" : "; ") + step.name + ": " + step.detail;
    }
  }
  if (opt.json) {
    Json out = stats_json(stats);
    Json steps = Json::array();
    for (const auto& step : granted.steps) {
      steps.push_back({{"step", step.name},
                       {"requested", step.requested},
                       {"granted", step.granted},
                       {"detail", step.detail}});
    }
    out["rate_hz"] = opt.rate_hz;
    out["priority"] = granted.priority;
    out["priority_requested"] = opt.priority;
    out["policy"] = granted.known ? policy_name(granted.policy) : "unknown";
    out["sched_fifo_granted"] = fifo;
    out["realtime_setup"] = std::move(steps);
    out["ik_solved"] = workload.solved();
    out["fault"] = control::to_string(fault.reason);
    out["telemetry_error"] = telemetry_error.empty() ? Json(nullptr) : Json(telemetry_error);
    print_json(out);
  } else {
    std::printf("kr210ctl jitter: %.0f Hz, %.1f s, %s %d%s, loopback + IK workload\n", opt.rate_hz,
                opt.duration_s, granted.known ? policy_name(granted.policy) : "?", granted.priority,
                fifo || opt.priority == 0 ? "" : " (SCHED_FIFO was requested and refused)");
    if (!refused.empty()) {
      std::printf("refused: %s\n", refused.c_str());
    }
    std::printf("%s", stats.to_text().c_str());
    std::printf("IK solved in %llu cycles\n", static_cast<unsigned long long>(workload.solved()));
    if (fault.latched()) {
      std::printf("fault: %s\n", fault.message.data());
    }
  }
  return fault.latched() || !telemetry_error.empty() ? kExitFailure : kExitOk;
}

const Registrar cmd_jitter_registrar(
    "jitter", "measure the control loop's wake-up latency and compute time",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<JitterOptions>();
      app.add_option("--rate", opt->rate_hz, "loop rate [Hz]")
          ->check(real_in(100.0, 4000.0, "Hz"))
          ->capture_default_str();
      app.add_option("--duration", opt->duration_s, "run time [s]")
          ->check(real_in(0.001, 86400.0, "s"))
          ->capture_default_str();
      app.add_option("--priority", opt->priority, "SCHED_FIFO priority (0 = SCHED_OTHER)")
          ->check(integer_in(0, 99))
          ->capture_default_str();
      app.add_option("--cpu", opt->cpu, "pin the loop to this CPU (-1: no)")
          ->check(integer_in(-1, 1023))
          ->capture_default_str();
      app.add_flag("--no-mlock", opt->no_mlock, "do not mlockall");
      app.add_option("--telemetry", opt->telemetry, "also write the per-cycle telemetry CSV here");
      app.add_flag("--json", opt->json, "one JSON object on stdout");
      add_robot_config(app, opt->robot_path);
      return [opt] { return run_jitter(*opt); };
    });

}  // namespace
}  // namespace kr210::cli
