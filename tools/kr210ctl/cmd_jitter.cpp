// kr210ctl jitter [--rate HZ] [--duration S] [--priority P] [--cpu N] [--no-mlock] [--json]
//
// Runs the real control loop (realtime clock, loopback machine) with a real workload each cycle:
// IK of a moving target (all branches, nearest solution) on top of the loop's own trajectory
// sampling of PTP moves kept running back and forth. Prints wake-up latency and compute time
// statistics (min, p50, p99, p99.9, max, histogram) and the overruns.
// --json prints one line:
//   {"cycles":N,"overruns":N,"wakeup_latency_us":{"min":..,"p50":..,"p99":..,"p999":..,"max":..,
//    "mean":..},"compute_us":{same keys},...more keys}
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

int run_jitter(const JitterOptions& opt) {
  if (opt.duration_s <= 0.0) {
    throw UsageError("--duration must be > 0 s");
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
  controller.shutdown();
  const control::StatsReport stats = controller.statistics();
  const control::FaultInfo fault = controller.status().fault;
  if (opt.json) {
    std::string json = stats.to_json();
    json.pop_back();  // extra keys after the contract ones
    char extra[256];
    std::snprintf(
        extra, sizeof extra, ",\"rate_hz\":%s,\"priority\":%d,\"ik_solved\":%llu,\"fault\":\"%s\"}",
        json_number(opt.rate_hz).c_str(), opt.priority,
        static_cast<unsigned long long>(workload.solved()), control::to_string(fault.reason));
    std::printf("%s%s\n", json.c_str(), extra);
  } else {
    std::printf("kr210ctl jitter: %.0f Hz, %.1f s, SCHED_FIFO %d, loopback + IK workload\n",
                opt.rate_hz, opt.duration_s, opt.priority);
    std::printf("%s", stats.to_text().c_str());
    std::printf("IK solved in %llu cycles\n", static_cast<unsigned long long>(workload.solved()));
    if (fault.latched()) {
      std::printf("fault: %s\n", fault.message.data());
    }
  }
  return fault.latched() ? kExitFailure : kExitOk;
}

const Registrar cmd_jitter_registrar(
    "jitter", "measure the control loop's wake-up latency and compute time",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<JitterOptions>();
      app.add_option("--rate", opt->rate_hz, "loop rate [Hz]")
          ->check(CLI::Range(100.0, 4000.0))
          ->capture_default_str();
      app.add_option("--duration", opt->duration_s, "run time [s]")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
      app.add_option("--priority", opt->priority, "SCHED_FIFO priority (0 = SCHED_OTHER)")
          ->check(CLI::Range(0, 99))
          ->capture_default_str();
      app.add_option("--cpu", opt->cpu, "pin the loop to this CPU (-1: no)")
          ->check(CLI::Range(-1, 1023))
          ->capture_default_str();
      app.add_flag("--no-mlock", opt->no_mlock, "do not mlockall");
      app.add_option("--telemetry", opt->telemetry, "also write the per-cycle telemetry CSV here");
      app.add_flag("--json", opt->json, "one JSON object on stdout");
      add_robot_config(app, opt->robot_path);
      return [opt] { return run_jitter(*opt); };
    });

}  // namespace
}  // namespace kr210::cli
