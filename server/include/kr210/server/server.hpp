#pragma once
/// kr210::server, the front door: the control plane of `kr210ctl serve`. An HTTP + WebSocket
/// server (civetweb) over one control::Controller, API v1 as docs/api/openapi.yaml documents it:
///
///   Server server(robot, controller_config, scene, backend, options);  // backend: configured
///   server.start();          // binds options.listen, starts its threads
///   server.enable();         // or POST /api/v1/enable: Controller up, loop in realtime clock
///   ... until a signal ...
///   server.stop();           // controlled stop, drives disabled, telemetry complete, unbound
///
/// Enable builds a Controller on `backend` (configure, activate, start_realtime) with the jog
/// hook (jog.hpp) and options.extra_hook chained; disable shuts it down (controlled stop,
/// hw.deactivate, telemetry finished). Moves, gripper actions and pick-and-place are jobs: a
/// queue run in order by one worker thread (planning happens there, never on a request thread
/// or the loop). Commands reach the loop only through the Controller's command ring, state only
/// through status()/poll_event(): the control thread never waits for the server.
///
/// Access (docs/control-plane.md): every request passes check_request (request.hpp) before any
/// handler: Host allowed, Origin the server's own or allowed, JSON content type on a state
/// change, and the token where options.auth asks for it ("Authorization: Bearer T" with the
/// token of options.token_file, created 0600 at the first start when needed). Bodies above
/// options.max_body_bytes get 413, malformed ones 400, a full job queue 429.
///
/// Threads: construct, start, enable, disable, stop and destroy on one set-up thread (enable and
/// disable are also served to requests, serialised inside). Allocates; nothing here runs on the
/// control thread except the hooks.

#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/server/jog.hpp"
#include "kr210/server/request.hpp"
#include "kr210/server/session_backend.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace kr210::server {

struct ServerOptions {
  /// ADDR:PORT[,ADDR:PORT...] (port 0: any free port, see port()). Each address is judged on
  /// its own: any that is not loopback sets up the token.
  std::string listen = "127.0.0.1:8210";
  /// Needed when a listen address is not loopback, or under AuthMode::always: read, or created
  /// (0600) with a new token.
  std::string token_file;
  AuthMode auth = AuthMode::local;
  std::vector<std::string> allow_hosts;    ///< Host names accepted besides the built-in ones
  std::vector<std::string> allow_origins;  ///< other pages' origins that may use the API
  std::size_t max_queued_jobs = 64;        ///< beyond: 429
  /// State and event messages queued per WebSocket client (about 1 s at 50 Hz); a client whose
  /// queue is full stops reading and is dropped.
  std::size_t ws_queue_messages = 64;
  std::size_t max_ws_frame_bytes = 64 * 1024;  ///< a larger client frame: closed with 1009
  std::string www_dir;  ///< static files for "/" and "/pendant/..." (empty: none, 404)
  std::size_t max_body_bytes = 64 * 1024;
  int threads = 32;        ///< civetweb worker threads (each connection holds one)
  bool debug_api = false;  ///< POST /api/v1/debug/fault (tests only)
  /// GET /api/v1/model: the robot and scene geometry the pendant draws (kr210ctl fills it; null:
  /// 404).
  Json model;
  JogLimits jog;
  /// Check every planned PTP and LIN against the scene before it runs (control::SceneCheck);
  /// false only to make a collision on purpose (tests). The recovery rule applies either way, and
  /// jogs are always checked.
  bool check_motions = true;
  /// After an acknowledged collision, until the arm is clear again: the speed cap of moves and
  /// jogs [%], and only moves that increase the clearance are accepted.
  double recovery_speed_pct = 10.0;
  /// Telemetry of each enable: this path for the first, PATH.N for the N-th after it (empty:
  /// none).
  std::string telemetry;
  /// Runs before the jog hook (must outlive stop()); while it drives the arm
  /// (CycleHook::drives_motion(), the real-time plane) the jog stands aside.
  control::CycleHook* extra_hook = nullptr;
  /// The "realtime" object of GET /api/v1/status (the real-time plane's peer and counters);
  /// null when empty. Called on request threads.
  std::function<Json()> realtime_status;
};

class Server {
 public:
  /// Keeps references to all of them; they must outlive the server.
  Server(const config::RobotConfig& robot, const config::ControllerConfig& controller,
         const config::SceneConfig& scene, SessionBackend& backend, ServerOptions options);
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;
  ~Server();

  /// Binds and starts serving. Throws std::runtime_error naming the address, or the token
  /// file and what is wrong with it.
  void start();
  /// Controller up and running (idempotent). Throws on a backend failure.
  void enable();
  /// Controlled stop and drives disabled (idempotent); queued jobs are cancelled.
  void disable();
  /// disable(), then stop serving and join every thread. Idempotent.
  void stop();

  /// The port bound (after start).
  [[nodiscard]] int port() const noexcept;
  /// The status document of GET /api/v1/status.
  [[nodiscard]] Json status_json() const;
  /// The path of the token file in use (empty when the listen address is loopback).
  [[nodiscard]] std::string token_file() const;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Reads the token from `path`, or creates the file (mode 0600, 32 random bytes as hex) when it
/// does not exist. Throws when it exists but is readable by group or others, or is empty.
[[nodiscard]] std::string load_or_create_token(const std::string& path);

}  // namespace kr210::server
