// kr210ctl serve [--backend B] [--listen ADDR:PORT[,ADDR:PORT]] [--enable] [--www DIR]
//                [--token-file FILE] [--auth local|always] [--allow-host NAME]...
//                [--allow-origin URL]...
//                [--telemetry FILE] [--rate HZ] [--object-xyz X Y Z | --spawn N]
//                [--debug-api] [--port-file FILE] [--controller FILE] [--config FILE]
//                [--scene FILE] [--can-config FILE] [--no-motion-check] [--recovery-speed P]
//                [--rt-listen ADDR:PORT --rt-peer ADDR[:PORT] [--rt-timeout-cycles N] [--rt-speed
//                P]]
//
// A long-running controller with the control plane of API v1 (docs/api/openapi.yaml, README
// "Drive it from outside"): brings the backend up (configure), serves HTTP + WebSocket on
// --listen (default 127.0.0.1:8210; port 0 takes a free port, written to --port-file), and runs
// the control loop in realtime clock while enabled (POST /api/v1/enable, or --enable at start).
// A listen address other than loopback (or --auth always) needs the bearer token of
// --token-file (created 0600 at the first start); Host, Origin and Content-Type are checked on
// every request (docs/control-plane.md). SIGINT/SIGTERM: controlled stop, drives disabled,
// telemetry complete, exit 0. Every PTP and LIN of POST /api/v1/move is checked against the scene
// (--scene) before it runs (--no-motion-check: not, to make a collision on purpose in a test), and
// every jog stops short of it. After an acknowledged collision only moves that increase the
// clearance run, at most at --recovery-speed percent, until the arm is clear (status
// "recovering"). Logs go to stderr; state and events are on the API. Exit 1 when the backend or
// the listener fails, 2 on bad arguments or configuration.
#include "backend_registry.hpp"
#include "cli_util.hpp"
#include "command.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/fail_safe.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kr210/server/server.hpp"
#include "pendant_page.hpp"
#include "serve_realtime.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace kr210::cli {
namespace {

struct ServeOptions {
  std::string backend;  // empty: the controller file's
  std::string listen = "127.0.0.1:8210";
  std::string controller_path;
  std::string robot_path;
  std::string scene_path = config::default_scene_path();
  std::string can_path;
  std::string token_file;
  std::string auth = "local";
  std::vector<std::string> allow_hosts;
  std::vector<std::string> allow_origins;
  std::string www;
  std::string telemetry;
  std::string port_file;
  double rate_hz = 0.0;  // 0: the controller file's
  std::vector<double> object_xyz;
  int spawn = 0;
  bool enable = false;
  bool debug_api = false;
  bool no_motion_check = false;
  double recovery_speed_pct = 10.0;
  std::size_t max_body = 64 * 1024;
  RealtimeOptions realtime;  // the real-time plane (serve_realtime.hpp)
};

std::string default_token_file() {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  const char* home = std::getenv("HOME");
  const std::string base = xdg != nullptr && *xdg != '\0' ? std::string(xdg)
                           : home != nullptr              ? std::string(home) + "/.config"
                                                          : std::string(".");
  return base + "/kr210ctl/serve.token";
}

int run_serve(const ServeOptions& opt) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("serve"));
  const config::RobotConfig robot = config::load_robot(opt.robot_path);
  config::ControllerConfig cfg = config::load_controller(opt.controller_path);
  if (!opt.backend.empty()) {
    cfg.backend = opt.backend;
  }
  cfg.rate_hz = backend_rate_hz(cfg.backend, cfg.rate_hz);  // rsi: the KRC's cycle
  if (opt.rate_hz > 0.0) {
    cfg.rate_hz = opt.rate_hz;
  }
  cfg.telemetry.enabled = false;  // per enable, from --telemetry (server::ServerOptions)
  if (!opt.telemetry.empty()) {
    check_writable(opt.telemetry, "--telemetry");
  }
  const config::SceneConfig scene = config::load_scene(opt.scene_path, robot);

  BackendContext context;
  context.robot = &robot;
  context.clock = ClockMode::realtime;
  context.period_s = cfg.period_s();
  context.scene_path = opt.scene_path;
  context.can_path = opt.can_path;
  if (!opt.object_xyz.empty()) {
    std::ostringstream xyz;
    xyz << opt.object_xyz[0] << ',' << opt.object_xyz[1] << ',' << opt.object_xyz[2];
    context.options["target_xyz"] = xyz.str();
  } else if (opt.spawn > 0) {
    context.options["target_index"] = std::to_string(opt.spawn);
  }

  server::ServerOptions options;
  options.listen = opt.listen;
  options.token_file = opt.token_file.empty() ? default_token_file() : opt.token_file;
  options.auth = opt.auth == "always" ? server::AuthMode::always : server::AuthMode::local;
  for (const std::string& name : opt.allow_hosts) {
    // CLI11 takes "[::1]" for a list and passes "::1": an IPv6 literal goes back in brackets.
    const bool ipv6 = name.find(':') != std::string::npos && name.front() != '[';
    options.allow_hosts.push_back(ipv6 ? "[" + name + "]" : name);
  }
  options.allow_origins = opt.allow_origins;
  // The pendant: found from the executable (installed or build tree), never a source path.
  if (const auto www = find_pendant_dir(opt.www)) {
    options.www_dir = www->string();
  } else if (!opt.www.empty()) {
    spdlog::error("serve: --www {}: no index.html there", opt.www);
    return kExitUsage;
  } else {
    spdlog::warn("serve: {}", pendant_missing_hint());
  }
  options.model = pendant_model(robot, scene);
  options.telemetry = opt.telemetry;
  options.debug_api = opt.debug_api;
  options.check_motions = !opt.no_motion_check;
  options.recovery_speed_pct = opt.recovery_speed_pct;
  options.max_body_bytes = opt.max_body;

  // The real-time plane, bound before the backend comes up (a taken port is a usage error
  // before anything moves). Its hook goes into every Controller the server enables.
  std::unique_ptr<RealtimePlane> realtime;
  if (!opt.realtime.listen.empty()) {
    try {
      realtime = std::make_unique<RealtimePlane>(robot, opt.realtime);
    } catch (const std::runtime_error& e) {
      if (dynamic_cast<const UsageError*>(&e) != nullptr) {
        throw;
      }
      spdlog::error("serve: {}", e.what());
      return kExitFailure;
    }
    options.extra_hook = &realtime->hook();
    options.realtime_status = [plane = realtime.get()] { return plane->status_json(); };
  }

  // SIGINT/SIGTERM/SIGHUP: a stop request; SIGPIPE ignored; a crash: the drives are stopped
  // (control/fail_safe.hpp: each enable's Controller arms the backend).
  control::install_fail_safe();
  auto hw = make_backend(cfg.backend, context);
  server::SessionBackend backend(*hw);
  {
    const hal::Status configured = backend.configure();
    if (!configured.ok) {
      spdlog::error("serve: configure {}: {}", cfg.backend, configured.message);
      return kExitFailure;
    }
  }
  server::Server server(robot, cfg, scene, backend, options);
  try {
    server.start();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kExitFailure;
  }
  if (!opt.port_file.empty()) {
    std::ofstream(opt.port_file) << server.port() << "\n";
  }
  if (!options.www_dir.empty()) {
    spdlog::info("serve: pendant page from {} at http://{}:{}/", options.www_dir,
                 opt.listen.substr(0, opt.listen.rfind(':')), server.port());
  }
  int status = kExitOk;
  if (opt.enable) {
    try {
      server.enable();
    } catch (const std::exception& e) {
      spdlog::error("serve: enable: {}", e.what());
      status = kExitFailure;
    }
  }
  while (status == kExitOk && control::stop_signal_received() == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (const int signal = control::stop_signal_received(); signal != 0) {
    spdlog::info("serve: signal {}: controlled stop, drives disabled", signal);
  }
  try {
    server.stop();
  } catch (const std::exception& e) {
    spdlog::error("serve: stop: {}", e.what());
    status = kExitFailure;
  }
  const hal::Status shut = hw->shutdown();
  if (!shut.ok) {
    spdlog::error("serve: shutdown {}: {}", cfg.backend, shut.message);
    status = kExitFailure;
  }
  spdlog::info("serve: done");
  return status;
}

const Registrar cmd_serve_registrar(
    "serve",
    "long-running controller with the HTTP/WebSocket control plane (API v1); SIGINT/SIGTERM stop "
    "it cleanly",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<ServeOptions>();
      opt->controller_path = config::default_controller_path();
      app.add_option("--backend", opt->backend,
                     "sim | can | loopback | rsi (default: the config's)");
      app.add_option("--listen", opt->listen,
                     "ADDR:PORT to serve on (not loopback: a bearer token is required; port 0: "
                     "a free port)")
          ->capture_default_str();
      app.add_flag("--enable", opt->enable, "enable at start (else POST /api/v1/enable)");
      app.add_option("--controller", opt->controller_path, "controller file")
          ->capture_default_str();
      add_robot_config(app, opt->robot_path);
      add_can_config(app, opt->can_path);
      app.add_option("--scene", opt->scene_path, "scene file (sim, pick-place)")
          ->capture_default_str();
      app.add_option("--token-file", opt->token_file,
                     "bearer token file of a non-loopback listener (default: "
                     "$XDG_CONFIG_HOME or ~/.config, kr210ctl/serve.token; created 0600)");
      app.add_option("--auth", opt->auth,
                     "who needs the bearer token: local (peers that are not loopback) or always "
                     "(every peer, for a PC several people log into)")
          ->check(CLI::IsMember({"local", "always"}))
          ->capture_default_str();
      app.add_option("--allow-host", opt->allow_hosts,
                     "a Host name to accept besides localhost, the loopback and listen "
                     "addresses (repeatable; docs/control-plane.md)")
          ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
          ->check([](const std::string& v) {
            const bool bracketed =
                (v.size() > 2 && v.front() == '[' && v.back() == ']') ||
                v.find_first_not_of("0123456789abcdefABCDEF:.") == std::string::npos;
            return v.empty() || v.find_first_of("/@ ") != std::string::npos ||
                           (!bracketed && v.find(':') != std::string::npos)
                       ? std::string("give a host name (or [IPv6]) without scheme or port")
                       : std::string();
          });
      app.add_option("--allow-origin", opt->allow_origins,
                     "the origin of another page that may use the API, scheme://host[:port] "
                     "(repeatable; docs/control-plane.md)")
          ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
          ->check([](const std::string& v) {
            const auto scheme = v.find("://");
            return (v.rfind("http://", 0) != 0 && v.rfind("https://", 0) != 0) ||
                           v.find('/', scheme + 3) != std::string::npos || v.size() <= scheme + 3
                       ? std::string("give scheme://host[:port], e.g. http://127.0.0.1:8080")
                       : std::string();
          });
      app.add_option(
          "--www", opt->www,
          "pendant page directory (default: $KR210_PENDANT_DIR, else share/kr210/pendant above the "
          "executable)");
      app.add_option("--telemetry", opt->telemetry,
                     "telemetry CSV of the first enable (FILE.N for later ones)");
      app.add_option("--rate", opt->rate_hz, "loop rate [Hz] (default: the controller file's)")
          ->check(real_in(100.0, 4000.0, "Hz"));
      auto* xyz =
          app.add_option("--object-xyz", opt->object_xyz, "sim: the cylinder's centre [m] at start")
              ->expected(3)
              ->check(position_value());
      app.add_option("--spawn", opt->spawn, "sim: the cylinder at spawn location N at start")
          ->check(integer_in(1, 99))
          ->excludes(xyz);
      app.add_flag("--debug-api", opt->debug_api,
                   "test only: POST /api/v1/debug/fault latches a real command fault");
      app.add_flag("--no-motion-check", opt->no_motion_check,
                   "test only: moves are not checked against the scene before they run");
      app.add_option("--recovery-speed", opt->recovery_speed_pct,
                     "speed cap [%] after an acknowledged collision, until the arm is clear")
          ->check(speed_percent())
          ->capture_default_str();
      app.add_option("--port-file", opt->port_file, "write the bound port here");
      app.add_option("--max-body", opt->max_body, "largest request body [bytes]")
          ->check(integer_in(256, 16 * 1024 * 1024, "bytes"))
          ->capture_default_str();
      add_realtime_options(app, opt->realtime);
      return [opt] { return run_serve(*opt); };
    });

}  // namespace
}  // namespace kr210::cli
