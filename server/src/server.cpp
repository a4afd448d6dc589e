// The control plane: civetweb glue, the session (Controller lifecycle), the job queue, the event
// pump and the state stream. See server.hpp for the threads.
#include "kr210/server/server.hpp"

#include "kr210/control/fail_safe.hpp"
#include "kr210/control/hook_chain.hpp"
#include "kr210/control/pick_place.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include "motion_guard.hpp"

#include <civetweb.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/stat.h>

namespace kr210::server {
namespace {

using Clock = std::chrono::steady_clock;

Json json_vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    a.push_back(v[i]);
  }
  return a;
}

const char* safety_name(control::SafetyState s) {
  switch (s) {
    case control::SafetyState::ok:
      return "ok";
    case control::SafetyState::stopping:
      return "stopping";
    case control::SafetyState::fault:
      return "fault";
  }
  return "unknown";
}

const char* reason_text(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 202:
      return "Accepted";
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 409:
      return "Conflict";
    case 403:
      return "Forbidden";
    case 413:
      return "Payload Too Large";
    case 415:
      return "Unsupported Media Type";
    case 421:
      return "Misdirected Request";
    case 429:
      return "Too Many Requests";
    default:
      return status >= 500 ? "Internal Server Error" : "Error";
  }
}

/// The JSON text of `j`; bytes that are not UTF-8 (none should reach here: the gate refuses
/// them) become U+FFFD instead of an exception.
std::string dump(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

// Every answer closes its connection (keep-alive off, civetweb option): a worker thread is not
// held by an idle client, and a client never reuses a connection the server is closing (the
// "other side closed" of a fetch that raced civetweb's keep-alive timeout).
int send_json(mg_connection* conn, int status, const Json& body, const std::string& extra = "") {
  const std::string text = dump(body);
  mg_printf(conn,
            "HTTP/1.1 %d %s\r\nContent-Type: application/json\r\nContent-Length: %zu\r\n"
            "Cache-Control: no-store\r\nConnection: close\r\n%s\r\n",
            status, reason_text(status), text.size(), extra.c_str());
  mg_write(conn, text.data(), text.size());
  return status;
}

int send_error(mg_connection* conn, int status, const std::string& message,
               const std::string& extra = "") {
  return send_json(conn, status, Json{{"error", message}}, extra);
}

/// "HOST" of "HOST:PORT" ("[::1]:0" -> "[::1]").
std::string listen_host(const std::string& address) {
  const auto colon = address.rfind(':');
  return colon == std::string::npos ? std::string() : address.substr(0, colon);
}

bool loopback_host(const std::string& host) {
  return host == "localhost" || host == "[::1]" || is_loopback(host);
}

/// The addresses of this host's interfaces ("192.0.2.7", "[fe80::1]"), for a wildcard listener.
std::vector<std::string> interface_addresses() {
  std::vector<std::string> out;
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) {
    return out;
  }
  for (ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
    if (a->ifa_addr == nullptr) {
      continue;
    }
    char text[INET6_ADDRSTRLEN] = {0};
    if (a->ifa_addr->sa_family == AF_INET) {
      ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(a->ifa_addr)->sin_addr, text,
                  sizeof text);
      out.emplace_back(text);
    } else if (a->ifa_addr->sa_family == AF_INET6) {
      ::inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(a->ifa_addr)->sin6_addr, text,
                  sizeof text);
      out.push_back("[" + std::string(text) + "]");
    }
  }
  ::freeifaddrs(list);
  return out;
}

/// Why a motion ended, from the controller's events.
struct Outcome {
  enum class Kind { done, failed, rejected, stopped } kind = Kind::done;
  std::string message;
};

struct Job {
  std::uint64_t id = 0;
  std::string kind;  // "move", "gripper", "pick-place"
  std::string state = "queued";
  Json request;
  Json result;  // null until known
  std::string error;
  double created_s = 0.0;
  double started_s = -1.0;
  double finished_s = -1.0;
  [[nodiscard]] Json to_json() const {
    return Json{{"id", id},
                {"kind", kind},
                {"state", state},
                {"request", request},
                {"result", result},
                {"error", error.empty() ? Json(nullptr) : Json(error)},
                {"created_s", created_s},
                {"started_s", started_s < 0 ? Json(nullptr) : Json(started_s)},
                {"finished_s", finished_s < 0 ? Json(nullptr) : Json(finished_s)}};
  }
};

/// A job ends with this: "failed" with its message (and an optional result).
struct JobFailure : std::runtime_error {
  JobFailure(const std::string& message, Json result_ = nullptr)
      : std::runtime_error(message), result(std::move(result_)) {}
  Json result;
};
struct JobCancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// One stream client with its own bounded queue and sender thread: a client that stops reading
/// blocks only its sender (civetweb's write gives up after request_timeout_ms) and is dropped
/// when its queue fills; the streamer, the event pump and disable() never wait for it.
struct WsClient {
  mg_connection* conn = nullptr;
  double period_s = 0.02;
  Clock::time_point next{};  // under Impl::ws_mutex_
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<std::string> queue;  // under mutex
  bool closing = false;           // under mutex: ws_close, the sender ends
  bool dropped = false;           // under mutex: the queue filled or a write failed
  std::thread sender;
};

}  // namespace

class Server::Impl {
 public:
  Impl(const config::RobotConfig& robot, const config::ControllerConfig& controller,
       const config::SceneConfig& scene, SessionBackend& backend, ServerOptions options)
      : robot_(robot),
        controller_config_(controller),
        scene_(scene),
        backend_(backend),
        options_(std::move(options)),
        jog_(robot.model, options_.jog, controller.period_s()),
        guard_(robot, scene, {options_.check_motions, options_.recovery_speed_pct}),
        jog_guard_(robot, scene),
        start_(Clock::now()) {
    // Jogs stop short of the scene (the predictive check on the control thread), always.
    jog_.set_guard(&jog_guard_);
    guard_.set_jog_guard(&jog_guard_);
    // The extra hook (the real-time plane) first: while it drives the arm the jog sees
    // MotionMode::streaming and stands aside (control::CycleHookChain).
    hooks_.add(options_.extra_hook);
    hooks_.add(&jog_);
  }

  ~Impl() {
    try {
      stop();
    } catch (const std::exception& e) {
      spdlog::error("serve: stop failed: {}", e.what());
    }
  }

  // ------------------------------------------------------------------ lifecycle (set-up)
  void start() {
    // Each listen address on its own: any one that is not loopback needs the token.
    std::vector<std::string> remote;
    std::string host;
    std::size_t from = 0;
    while (from <= options_.listen.size()) {
      const std::size_t comma = std::min(options_.listen.find(',', from), options_.listen.size());
      const std::string address = options_.listen.substr(from, comma - from);
      const std::string h = listen_host(address);
      if (h.empty()) {
        throw std::runtime_error("--listen " + options_.listen + ": give ADDR:PORT[,ADDR:PORT]");
      }
      host = host.empty() ? h : host;
      std::string name = h;
      std::transform(name.begin(), name.end(), name.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      if (name == "0.0.0.0" || name == "[::]") {
        const std::vector<std::string> own = interface_addresses();
        policy_.hosts.insert(policy_.hosts.end(), own.begin(), own.end());
      } else {
        policy_.hosts.push_back(name);
      }
      if (!loopback_host(name)) {
        remote.push_back(address);
      }
      from = comma + 1;
    }
    for (std::string name : options_.allow_hosts) {
      std::transform(name.begin(), name.end(), name.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      policy_.hosts.push_back(name);
    }
    policy_.origins = options_.allow_origins;
    policy_.auth = options_.auth;
    if (!remote.empty() || options_.auth == AuthMode::always) {
      token_ = load_or_create_token(options_.token_file);
      token_path_ = options_.token_file;
      policy_.token = token_;
      spdlog::info(
          "serve: {}: clients need the bearer token in {}",
          remote.empty() ? std::string("--auth always") : "non-loopback listener " + remote.front(),
          token_path_);
    }
    if (!options_.www_dir.empty()) {
      char resolved[PATH_MAX];
      if (::realpath(options_.www_dir.c_str(), resolved) == nullptr) {
        throw std::runtime_error("serve: the page folder " + options_.www_dir + " is not there");
      }
      www_real_ = resolved;
    }
    // Plain HTTP only: Debian 12's civetweb 1.15 loads OpenSSL 3 at run time with the 1.1 ABI
    // and crashes on the first TLS handshake (README "Drive it from outside": TLS in front).
    const std::string ports = options_.listen;
    const std::string threads = std::to_string(std::max(2, options_.threads));
    // Timeouts: request_timeout_ms bounds reading the head and each body read (a slow client)
    // and each write (a client that stops reading); keep-alive off, so a connection holds a
    // worker thread for one request only; a WebSocket client is pinged after 1 s of silence
    // and closed after 5 pings unanswered (a client that stopped reading).
    std::vector<const char*> opts = {
        "listening_ports", ports.c_str(), "num_threads", threads.c_str(), "request_timeout_ms",
        "3000", "enable_keep_alive", "no", "max_request_size", "16384", "websocket_timeout_ms",
        "1000", "enable_websocket_ping_pong", "yes", "tcp_nodelay", "1",
        // No CORS of civetweb's own (it answers "*"): the gate
        // and preflight() below decide.
        "access_control_allow_origin", "", "access_control_allow_methods", "",
        "access_control_allow_headers", ""};
    opts.push_back(nullptr);
    mg_init_library(0);
    library_ = true;
    mg_callbacks callbacks{};
    // Every request thread gets an alternate signal stack: a request that overflows its stack (a
    // body nested hundreds deep) still runs the crash stop (kr210/control/fail_safe.hpp).
    callbacks.init_thread = [](const mg_context*, int) -> void* {
      control::install_signal_stack();
      return nullptr;
    };
    callbacks.log_message = [](const mg_connection*, const char* message) {
      spdlog::warn("serve: civetweb: {}", message);
      return 1;
    };
    // What civetweb refuses before any handler (a request line that is not HTTP, a head too
    // large) is answered in JSON and our own words too.
    callbacks.http_error = [](mg_connection* conn, int status, const char* /*message*/) {
      (void)send_error(conn, status,
                       status >= 500 ? "the server could not answer this request"
                                     : "the request is not HTTP this server reads (status " +
                                           std::to_string(status) + ")");
      return 0;
    };
    char error_text[256] = {0};
    mg_init_data init{};
    init.callbacks = &callbacks;
    init.user_data = this;
    init.configuration_options = opts.data();
    mg_error_data error{};
    error.text = error_text;
    error.text_buffer_size = sizeof error_text;
    ctx_ = mg_start2(&init, &error);
    if (ctx_ == nullptr) {
      throw std::runtime_error("serve: cannot listen on " + options_.listen + ": " +
                               (error_text[0] != '\0' ? error_text : "civetweb failed to start"));
    }
    mg_server_port ports_out[4];
    const int n = mg_get_server_ports(ctx_, 4, ports_out);
    port_ = n > 0 ? ports_out[0].port : 0;
    mg_set_request_handler(ctx_, "/api/v1", &Impl::api_entry, this);
    mg_set_request_handler(ctx_, "/", &Impl::static_entry, this);
    mg_set_websocket_handler(ctx_, "/api/v1/stream", &Impl::ws_connect, &Impl::ws_ready,
                             &Impl::ws_data, &Impl::ws_close, this);
    running_.store(true);
    pump_ = std::thread([this] { pump_main(); });
    streamer_ = std::thread([this] { streamer_main(); });
    worker_ = std::thread([this] { worker_main(); });
    spdlog::info("serve: API v1 on http://{}:{} ({} backend, loop {:.0f} Hz)", host, port_,
                 backend_.name(), controller_config_.rate_hz);
  }

  void enable() {
    std::unique_lock<std::mutex> lock(session_mutex_);
    if (controller_) {
      return;
    }
    config::ControllerConfig cfg = controller_config_;
    cfg.telemetry.enabled = !options_.telemetry.empty();
    if (cfg.telemetry.enabled) {
      cfg.telemetry.path = sessions_ == 0 ? options_.telemetry
                                          : options_.telemetry + "." + std::to_string(sessions_);
    }
    jog_.reset();
    auto controller = std::make_unique<control::Controller>(robot_, cfg, backend_);
    controller->set_cycle_hook(&hooks_);
    controller->configure();
    controller->activate();
    controller->start_realtime();
    controller_ = std::move(controller);
    ++sessions_;
    spdlog::info("serve: enabled ({} backend, telemetry {})", backend_.name(),
                 cfg.telemetry.enabled ? cfg.telemetry.path : std::string("off"));
    lock.unlock();
    broadcast_event(Json{{"type", "event"}, {"kind", "enabled"}});
  }

  void disable() {
    cancel_queued("disabled");
    std::unique_ptr<control::Controller> controller;
    {
      std::lock_guard<std::mutex> lock(session_mutex_);
      if (!controller_) {
        return;
      }
      controller = std::move(controller_);
      disabling_ = true;
    }
    std::string error;
    try {
      controller->shutdown();
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::vector<Json> events;
    {
      std::lock_guard<std::mutex> lock(session_mutex_);
      drain_events(*controller, events);
      last_status_ = controller->status();
      const control::StatsReport stats = controller->statistics();
      const std::string telemetry_error = controller->telemetry_error();
      spdlog::info("serve: disabled after {} cycles, {} overruns, telemetry {} rows{}",
                   stats.cycles, stats.overruns, controller->telemetry_rows_written(),
                   telemetry_error.empty() ? "" : " (incomplete: " + telemetry_error + ")");
      controller.reset();
      disabling_ = false;
    }
    events.push_back(Json{{"type", "event"}, {"kind", "disabled"}});
    for (const Json& event : events) {
      broadcast_event(event);
    }
    if (!error.empty()) {
      throw std::runtime_error(error);
    }
  }

  void stop() {
    if (stopped_) {
      return;
    }
    stopped_ = true;
    std::string error;
    try {
      disable();
    } catch (const std::exception& e) {
      error = e.what();
    }
    running_.store(false);
    jobs_cv_.notify_all();
    if (ctx_ != nullptr) {
      mg_stop(ctx_);  // closes the WebSockets (ws_close) and joins civetweb's threads
      ctx_ = nullptr;
    }
    std::vector<std::shared_ptr<WsClient>> left;  // none expected: ws_close took them
    {
      std::lock_guard<std::mutex> lock(ws_mutex_);
      left.swap(clients_);
    }
    for (const auto& c : left) {
      {
        std::lock_guard<std::mutex> lock(c->mutex);
        c->closing = true;
      }
      c->cv.notify_all();
      if (c->sender.joinable()) {
        c->sender.join();
      }
    }
    for (std::thread* t : {&pump_, &streamer_, &worker_}) {
      if (t->joinable()) {
        t->join();
      }
    }
    if (library_) {
      mg_exit_library();
      library_ = false;
    }
    if (!error.empty()) {
      throw std::runtime_error(error);
    }
  }

  int port() const noexcept { return port_; }
  std::string token_file() const { return token_path_; }

  // ------------------------------------------------------------------------ status
  Json status_json() {
    control::ControllerStatus s;
    bool enabled = false;
    {
      std::lock_guard<std::mutex> lock(session_mutex_);
      enabled = controller_ != nullptr;
      s = enabled ? controller_->status() : last_status_;
    }
    ObjectTruth truth;
    {
      std::lock_guard<std::mutex> lock(truth_mutex_);
      truth = backend_.object_truth();
    }
    const kinematics::Pose tcp = kinematics::forward(robot_.model, s.q);
    const Eigen::Vector3d rpy = kinematics::rpy_from_rotation(tcp.rotation());
    const auto& g = robot_.gripper;
    const double open_gap = g.gap_at_zero_m - 2.0 * g.open_command_m;
    const double closed_gap = g.gap_at_zero_m - 2.0 * g.close_command_m;
    Json fault = nullptr;
    if (s.fault.latched()) {
      fault = Json{{"reason", control::to_string(s.fault.reason)},
                   {"joint", s.fault.joint},
                   {"value", s.fault.value},
                   {"limit", s.fault.limit},
                   {"message", s.fault.message.data()},
                   {"part", s.fault.part.data()},
                   {"obstacle", s.fault.obstacle.data()},
                   {"cycle", s.fault.cycle},
                   {"t_s", s.fault.t_s}};
    }
    Json truth_json = nullptr;
    if (truth.known) {
      truth_json =
          Json{{"object",
                {{"xyz", json_vec(truth.position_m)},
                 {"quat_xyzw", Json::array({truth.orientation.x(), truth.orientation.y(),
                                            truth.orientation.z(), truth.orientation.w()})}}},
               {"in_bin", control::inside_bin(scene_.bin, truth.position_m)}};
    }
    const std::uint64_t job = running_job_.load();
    const Json loop = loop_json();
    return Json{
        {"api", 1},
        {"backend", backend_.name()},
        {"enabled", enabled},
        {"safety", safety_name(s.safety)},
        {"phase", control::phase_name(s.phase)},
        {"motion", control::to_string(s.motion)},
        {"joints", {{"position", json_vec(s.q)}, {"velocity", json_vec(s.qd_cmd)}}},
        {"command", {{"position", json_vec(s.q_cmd)}, {"velocity", json_vec(s.qd_cmd)}}},
        {"tcp", {{"xyz", json_vec(tcp.translation())}, {"rpy", json_vec(rpy)}}},
        {"gripper",
         {{"width", s.gripper.opening_m},
          {"closed", s.gripper.holding || s.gripper.opening_m < 0.5 * (open_gap + closed_gap)},
          {"holding", s.gripper.holding},
          {"force", s.gripper.force_n}}},
        {"fault", fault},
        {"recovering", guard_.recovering(s)},
        {"job", job == 0 ? Json(nullptr) : Json(job)},
        {"jog", jog_json()},
        {"realtime", options_.realtime_status ? options_.realtime_status() : Json(nullptr)},
        {"ground_truth", truth_json},
        {"rate_hz", controller_config_.rate_hz},
        {"loop", loop},
        {"cycle", s.cycle},
        {"t_s", s.t_s}};
  }

 private:
  /// Loop statistics of the running session, refreshed at most every 0.25 s (the report
  /// allocates its histograms: not at the stream's rate).
  Json loop_json() {
    std::lock_guard<std::mutex> lock(session_mutex_);
    if (controller_ && Clock::now() - loop_stamp_ > std::chrono::milliseconds(250)) {
      const control::StatsReport r = controller_->statistics();
      loop_cache_ = Json{{"cycles", r.cycles},
                         {"overruns", r.overruns},
                         {"skipped_periods", r.skipped_periods},
                         {"max_consecutive_overruns", r.max_consecutive_overruns},
                         {"compute_max_us", r.compute.max_us},
                         {"wakeup_max_us", r.wakeup.max_us}};
      loop_stamp_ = Clock::now();
    }
    return loop_cache_;
  }

  /// The jog, and the last time it was stopped short of the scene.
  Json jog_json() const {
    const JogStops stops = jog_.stops();
    Json last = nullptr;
    if (stops.count > 0) {
      last = Json{{"link", stops.part}, {"object", stops.obstacle}};
    }
    return Json{{"active", jog_.active()}, {"stops", stops.count}, {"last_stop", last}};
  }

  double now_s() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  // ------------------------------------------------------------------ HTTP entry points
  static int api_entry(mg_connection* conn, void* data) {
    return static_cast<Impl*>(data)->handle_api(conn);
  }
  static int static_entry(mg_connection* conn, void* data) {
    return static_cast<Impl*>(data)->handle_static(conn);
  }

  /// The gate (request.hpp check_request) for this request; throws RequestError.
  void gate(const mg_connection* conn) const {
    const mg_request_info* ri = mg_get_request_info(conn);
    const auto header = [conn](const char* name) {
      const char* v = mg_get_header(conn, name);
      return std::string_view(v != nullptr ? v : "");
    };
    RequestHead head;
    head.method = ri->request_method != nullptr ? ri->request_method : "";
    head.path = ri->local_uri != nullptr ? ri->local_uri : "";
    head.query = ri->query_string != nullptr ? ri->query_string : "";
    head.peer = ri->remote_addr;
    head.host = header("Host");
    head.origin = header("Origin");
    head.sec_fetch_site = header("Sec-Fetch-Site");
    head.content_type = header("Content-Type");
    head.authorization = header("Authorization");
    check_request(head, policy_);
  }

  /// The CORS headers of an answer to an allowed other origin (--allow-origin), else none.
  std::string cors_headers(const mg_connection* conn) const {
    const char* origin = mg_get_header(conn, "Origin");
    const std::string allowed = allowed_cors_origin(origin != nullptr ? origin : "", policy_);
    return allowed.empty() ? std::string()
                           : "Access-Control-Allow-Origin: " + allowed + "\r\nVary: Origin\r\n";
  }

  /// Answers a refused or failed request, and logs what is not the client's fault.
  int answer_error(mg_connection* conn, const std::string& what, const std::exception& e) {
    if (const auto* r = dynamic_cast<const RequestError*>(&e); r != nullptr) {
      std::string extra = cors_headers(conn);
      if (r->status() == 401) {
        extra += "WWW-Authenticate: Bearer\r\n";
      }
      return send_error(conn, r->status(), r->what(), extra);
    }
    spdlog::error("serve: {}: {}", what, e.what());
    return send_error(conn, 500, "internal error while serving the request (see the serve log)");
  }

  /// OPTIONS, after the gate: a CORS preflight only for an --allow-origin origin.
  int preflight(mg_connection* conn) {
    const std::string cors = cors_headers(conn);
    mg_printf(conn,
              "HTTP/1.1 204 No Content\r\nAllow: GET, HEAD, POST, OPTIONS\r\n%s%s"
              "Content-Length: 0\r\nConnection: close\r\n\r\n",
              cors.c_str(),
              cors.empty() ? ""
                           : "Access-Control-Allow-Methods: GET, POST\r\n"
                             "Access-Control-Allow-Headers: Content-Type, Authorization\r\n"
                             "Access-Control-Max-Age: 600\r\n");
    return 204;
  }

  int handle_api(mg_connection* conn) {
    const mg_request_info* ri = mg_get_request_info(conn);
    const std::string method = ri->request_method != nullptr ? ri->request_method : "";
    const std::string path = ri->local_uri != nullptr ? ri->local_uri : "";
    try {
      gate(conn);
      if (method == "OPTIONS") {
        return preflight(conn);
      }
      std::string id;
      const Route* route = match_route(method, path, id);
      if (route == nullptr) {
        return send_error(conn, 404, "no resource " + path + " (see docs/api/openapi.yaml)",
                          cors_headers(conn));
      }
      Json body = Json::object();
      if (method == "POST") {
        body = parse_body(read_body(conn), options_.max_body_bytes);
      }
      return dispatch(conn, route->path, id, body);
    } catch (const std::exception& e) {
      return answer_error(conn, method + " " + path, e);
    }
  }

  std::string read_body(mg_connection* conn) {
    const mg_request_info* ri = mg_get_request_info(conn);
    const std::size_t limit = options_.max_body_bytes;
    if (ri->content_length > static_cast<long long>(limit)) {
      throw RequestError(413, "request body of " + std::to_string(ri->content_length) +
                                  " bytes exceeds the limit of " + std::to_string(limit));
    }
    std::string body;
    char buffer[4096];
    for (;;) {
      const int n = mg_read(conn, buffer, sizeof buffer);
      if (n <= 0) {
        break;
      }
      body.append(buffer, static_cast<std::size_t>(n));
      if (body.size() > limit) {
        throw RequestError(413,
                           "request body exceeds the limit of " + std::to_string(limit) + " bytes");
      }
    }
    return body;
  }

  int dispatch(mg_connection* conn, const std::string& route, const std::string& id,
               const Json& body) {
    const Json ok = Json{{"ok", true}};
    if (route == "/api/v1/status") {
      return send_json(conn, 200, status_json());
    }
    if (route == "/api/v1/model") {
      if (options_.model.is_null()) {
        return send_error(conn, 404, "no model: the server was started without one");
      }
      return send_json(conn, 200, options_.model);
    }
    if (route == "/api/v1/stream") {
      return send_error(conn, 400, "/api/v1/stream is a WebSocket: send an Upgrade request");
    }
    if (route == "/api/v1/enable") {
      try {
        enable();
      } catch (const std::exception& e) {
        return send_error(conn, 409, std::string("enable failed: ") + e.what());
      }
      return send_json(conn, 200, ok);
    }
    if (route == "/api/v1/disable") {
      try {
        disable();
      } catch (const std::exception& e) {
        return send_error(conn, 409, std::string("disable: ") + e.what());
      }
      return send_json(conn, 200, ok);
    }
    if (route == "/api/v1/jobs") {
      std::lock_guard<std::mutex> lock(jobs_mutex_);
      Json list = Json::array();
      for (const auto& [job_id, job] : jobs_) {
        list.push_back(job.to_json());
      }
      return send_json(conn, 200, Json{{"jobs", list}});
    }
    if (route == "/api/v1/jobs/{id}") {
      char* end = nullptr;
      const unsigned long long n = std::strtoull(id.c_str(), &end, 10);
      std::lock_guard<std::mutex> lock(jobs_mutex_);
      const auto it = end != id.c_str() && *end == '\0' ? jobs_.find(n) : jobs_.end();
      if (it == jobs_.end()) {
        return send_error(conn, 404, "no job " + id);
      }
      return send_json(conn, 200, it->second.to_json());
    }
    // Everything below needs the loop.
    const control::ControllerStatus s = controller_status_or_throw();
    if (route == "/api/v1/acknowledge") {
      with_controller([](control::Controller& c) { (void)c.acknowledge_fault(); });
      // The acknowledgement takes effect once the stop has ended.
      const auto until = Clock::now() + std::chrono::seconds(3);
      bool cleared = !s.fault.latched();
      while (!cleared && Clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        cleared = !controller_status_or_throw().fault.latched();
      }
      if (cleared && s.fault.reason == control::FaultReason::collision) {
        guard_.collision_acknowledged(s.fault);  // moves only away from it, slowly, until clear
      }
      return send_json(conn, 200, Json{{"ok", true}, {"cleared", cleared}});
    }
    if (route == "/api/v1/stop") {
      const std::size_t cancelled = cancel_queued("stopped by POST /api/v1/stop");
      (void)jog_.command(JogCommand{});
      with_controller([](control::Controller& c) { (void)c.request_stop(); });
      return send_json(conn, 200, Json{{"ok", true}, {"cancelled", cancelled}});
    }
    if (route == "/api/v1/jog") {
      const JogRequest r = parse_jog(body);
      JogCommand c;
      if (r.mode == JogRequest::Mode::joint) {
        c.kind = JogCommand::Kind::joint;
        c.axis = r.axis;
        c.fraction =
            std::copysign(guard_.speed_fraction(std::abs(r.speed_pct) / 100.0), r.speed_pct);
      } else if (r.mode == JogRequest::Mode::cartesian) {
        c.kind = JogCommand::Kind::cartesian;
        c.tool_frame = r.tool_frame;
        const double scale = guard_.speed_fraction(1.0);  // the recovery speed while recovering
        for (int i = 0; i < 3; ++i) {
          c.twist_fraction[static_cast<std::size_t>(i)] = scale * r.linear_pct[i] / 100.0;
          c.twist_fraction[static_cast<std::size_t>(i) + 3] = scale * r.angular_pct[i] / 100.0;
        }
      }
      if (c.kind != JogCommand::Kind::stop) {
        if (s.fault.latched()) {
          throw RequestError(409, "fault latched: POST /api/v1/acknowledge first");
        }
        // A running jog is not at rest (it drives the arm: MotionMode::streaming): renewing it
        // is fine, anything else that moves the arm is not.
        const bool jogging = s.motion == control::MotionMode::streaming && jog_.active();
        if (running_job_.load() != 0 || (!s.at_rest() && !jogging)) {
          throw RequestError(409, "busy: a job or motion is running (POST /api/v1/stop first)");
        }
      }
      jog_guard_.set_opening(s.gripper.opening_m);
      (void)guard_.recovering(s);  // refreshes the clearance the jog keeps while recovering
      std::lock_guard<std::mutex> lock(jog_mutex_);
      if (!jog_.command(c)) {
        throw RequestError(409, "jog commands arrive faster than the loop takes them");
      }
      return send_json(conn, 200, Json{{"ok", true}, {"deadman_s", options_.jog.deadman_s}});
    }
    if (route == "/api/v1/debug/fault") {
      if (!options_.debug_api) {
        throw RequestError(404, "the debug API is off (serve --debug-api)");
      }
      if (s.fault.latched() || !s.at_rest() || jog_.active()) {
        throw RequestError(409, "debug/fault needs the arm at rest without a fault");
      }
      jog_.inject_fault();
      return send_json(conn, 200, ok);
    }
    if (s.fault.latched()) {
      throw RequestError(409, std::string("fault latched (") + s.fault.message.data() +
                                  "): POST /api/v1/acknowledge first");
    }
    Job job;
    job.request = body;
    if (route == "/api/v1/move") {
      (void)parse_move(body, robot_.model.limits);
      job.kind = "move";
    } else if (route == "/api/v1/gripper") {
      (void)parse_gripper(body);
      job.kind = "gripper";
    } else if (route == "/api/v1/pick-place") {
      (void)parse_pick_place(body);
      job.kind = "pick-place";
    } else {
      return send_error(conn, 404, "no resource " + route);
    }
    const std::uint64_t job_id = queue(std::move(job));
    return send_json(conn, 202, Json{{"job", job_id}});
  }

  int handle_static(mg_connection* conn) {
    const mg_request_info* ri = mg_get_request_info(conn);
    const std::string path = ri->local_uri != nullptr ? ri->local_uri : "/";
    try {
      gate(conn);
      return serve_file(conn, path);
    } catch (const std::exception& e) {
      return answer_error(conn, "GET " + path, e);
    }
  }

  int serve_file(mg_connection* conn, const std::string& path) {
    const mg_request_info* ri = mg_get_request_info(conn);
    if (path.rfind("/api/", 0) == 0) {
      return send_error(conn, 404, "no resource " + path + " (API v1 is under /api/v1)");
    }
    if (std::strcmp(ri->request_method, "GET") != 0 &&
        std::strcmp(ri->request_method, "HEAD") != 0) {
      return send_error(conn, 405, "the page is read with GET");
    }
    if (options_.www_dir.empty()) {
      return send_error(conn, 404, "no pendant page: serve was started without --www");
    }
    if (path.find("..") != std::string::npos) {
      return send_error(conn, 400, "'..' in a path");
    }
    std::string file;
    if (path == "/" || path == "/pendant" || path == "/pendant/") {
      file = "/index.html";
    } else if (path.rfind("/pendant/", 0) == 0) {
      file = path.substr(8);
    } else {
      file = path;
    }
    // Only from inside the page folder: the path resolved (symbolic links followed) must
    // still be in it, and is what is sent.
    const std::string full = www_real_ + file;
    char resolved[PATH_MAX];
    struct stat st {};
    if (::realpath(full.c_str(), resolved) == nullptr ||
        std::string_view(resolved).substr(0, www_real_.size() + 1) != www_real_ + "/" ||
        ::stat(resolved, &st) != 0 || !S_ISREG(st.st_mode)) {
      return send_error(conn, 404, "no file " + path);
    }
    mg_send_file(conn, resolved);
    return 200;
  }

  // ------------------------------------------------------------------ WebSocket
  static int ws_connect(const mg_connection* conn, void* data) {
    auto* self = static_cast<Impl*>(data);
    const mg_request_info* ri = mg_get_request_info(conn);
    try {
      self->gate(conn);
      (void)parse_stream_rate(ri->query_string != nullptr ? ri->query_string : "",
                              self->controller_config_.rate_hz);
    } catch (const std::exception& e) {
      spdlog::warn("serve: WebSocket from {} refused", ri->remote_addr);
      // No handshake: the refusal as a plain answer (civetweb closes the connection after).
      (void)self->answer_error(const_cast<mg_connection*>(conn), "WebSocket", e);
      return 1;
    }
    // Registered before the handshake's answer goes out, so no event after it is missed; its
    // queue fills until ws_ready starts the sender. civetweb reuses connection objects: an entry
    // still holding this one is a leftover of a handshake that failed, and goes.
    auto client = std::make_shared<WsClient>();
    client->conn = const_cast<mg_connection*>(conn);
    client->period_s = 1.0 / parse_stream_rate(ri->query_string != nullptr ? ri->query_string : "",
                                               self->controller_config_.rate_hz);
    client->next = Clock::now();
    std::lock_guard<std::mutex> lock(self->ws_mutex_);
    std::erase_if(self->clients_,
                  [conn](const auto& c) { return c->conn == conn && !c->sender.joinable(); });
    self->clients_.push_back(std::move(client));
    return 0;
  }

  static void ws_ready(mg_connection* conn, void* data) {
    auto* self = static_cast<Impl*>(data);
    std::lock_guard<std::mutex> lock(self->ws_mutex_);
    for (const auto& c : self->clients_) {
      if (c->conn == conn && !c->sender.joinable()) {
        c->sender = std::thread([self, client = c.get()] { self->sender_main(*client); });
      }
    }
  }

  static int ws_data(mg_connection* conn, int opcode, char* /*data*/, size_t len, void* cbdata) {
    auto* self = static_cast<Impl*>(cbdata);
    // Clients only listen; a close frame ends the connection, and so does a frame beyond the
    // limit (1009, "message too big"; civetweb has buffered it by now, up to its own 2 GB).
    if ((opcode & 0xf) == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) {
      return 0;
    }
    if (len > self->options_.max_ws_frame_bytes) {
      static constexpr char kTooBig[] =
          "\x03\xf1"
          "message too big";
      (void)mg_websocket_write(conn, MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, kTooBig,
                               sizeof kTooBig - 1);
      return 0;
    }
    return 1;
  }

  static void ws_close(const mg_connection* conn, void* data) {
    auto* self = static_cast<Impl*>(data);
    std::shared_ptr<WsClient> client;
    {
      std::lock_guard<std::mutex> lock(self->ws_mutex_);
      const auto it = std::find_if(self->clients_.begin(), self->clients_.end(),
                                   [conn](const auto& c) { return c->conn == conn; });
      if (it == self->clients_.end()) {
        return;
      }
      client = *it;
      self->clients_.erase(it);
    }
    spdlog::info("serve: WebSocket client {} closed", mg_get_request_info(conn)->remote_addr);
    {
      std::lock_guard<std::mutex> lock(client->mutex);
      client->closing = true;
    }
    client->cv.notify_all();
    if (client->sender.joinable()) {
      client->sender.join();  // its write, if blocked, gives up within request_timeout_ms
    }
  }

  /// One client's sender: writes its queue; when dropped, a close frame (1008) and nothing more
  /// (civetweb's unanswered pings then end the connection).
  void sender_main(WsClient& c) {
    for (;;) {
      std::string text;
      {
        std::unique_lock<std::mutex> lock(c.mutex);
        c.cv.wait(lock, [&c] { return c.closing || c.dropped || !c.queue.empty(); });
        if (c.closing) {
          return;
        }
        if (c.dropped) {
          c.queue.clear();
          lock.unlock();
          static constexpr char kSlow[] =
              "\x03\xf0"
              "client too slow: its send queue filled";
          (void)mg_websocket_write(c.conn, MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, kSlow,
                                   sizeof kSlow - 1);
          lock.lock();
          c.cv.wait(lock, [&c] { return c.closing; });
          return;
        }
        text = std::move(c.queue.front());
        c.queue.pop_front();
      }
      if (mg_websocket_write(c.conn, MG_WEBSOCKET_OPCODE_TEXT, text.data(), text.size()) <= 0) {
        std::lock_guard<std::mutex> lock(c.mutex);
        c.dropped = true;
      }
    }
  }

  /// Queues `text` for `c` without waiting; a full queue drops the client. Under ws_mutex_.
  void offer(WsClient& c, const std::string& text) {
    {
      std::lock_guard<std::mutex> lock(c.mutex);
      if (c.dropped || c.closing) {
        return;
      }
      if (c.queue.size() >= options_.ws_queue_messages) {
        c.dropped = true;
        const mg_request_info* ri = mg_get_request_info(c.conn);
        spdlog::warn("serve: WebSocket client {} dropped: it stopped reading ({} messages queued)",
                     ri != nullptr ? ri->remote_addr : "?", c.queue.size());
      } else {
        c.queue.push_back(text);
      }
    }
    c.cv.notify_one();
  }

  void broadcast_event(const Json& event) {
    const std::string text = dump(event);
    std::lock_guard<std::mutex> lock(ws_mutex_);
    for (const auto& c : clients_) {
      offer(*c, text);
    }
  }

  void streamer_main() {
    control::install_signal_stack();
    while (running_.load()) {
      const auto now = Clock::now();
      bool due = false;
      {
        std::lock_guard<std::mutex> lock(ws_mutex_);
        for (const auto& c : clients_) {
          due = due || c->next <= now;
        }
      }
      if (due) {
        Json state = status_json();
        state["type"] = "state";
        const std::string text = dump(state);
        std::lock_guard<std::mutex> lock(ws_mutex_);
        for (const auto& c : clients_) {
          if (c->next <= now) {
            offer(*c, text);
            // Skip, never burst: a late tick does not send twice.
            c->next += std::chrono::duration_cast<Clock::duration>(
                std::chrono::duration<double>(c->period_s));
            if (c->next < now) {
              c->next = now;
            }
          }
        }
      }
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }

  // ------------------------------------------------------------------ events
  void pump_main() {
    control::install_signal_stack();
    std::vector<Json> events;
    std::uint64_t jog_stops = 0;
    while (running_.load()) {
      // A jog stopped short of the scene: an event, not a fault.
      if (const JogStops stops = jog_.stops(); stops.count != jog_stops) {
        jog_stops = stops.count;
        spdlog::info("serve: jog stopped short of {}: {} within the clearance", stops.obstacle,
                     stops.part);
        events.push_back(
            Json{{"type", "event"},
                 {"kind", "jog_stopped_short"},
                 {"link", stops.part},
                 {"object", stops.obstacle},
                 {"message", std::string("jog stopped short: ") + stops.part +
                                 " would come within the clearance of " + stops.obstacle}});
      }
      {
        std::lock_guard<std::mutex> lock(session_mutex_);
        if (controller_) {
          drain_events(*controller_, events);
        }
      }
      // Sent outside the session lock: a slow WebSocket client holds up the stream, never the
      // commands and the status.
      for (const Json& event : events) {
        broadcast_event(event);
      }
      events.clear();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  // Under session_mutex_: the events as stream messages into `out`, each logged and its
  // motion's outcome recorded.
  void drain_events(control::Controller& controller, std::vector<Json>& out) {
    control::Event e;
    while (controller.poll_event(e)) {
      if (e.kind == control::EventKind::fault_latched) {
        spdlog::warn("serve: {}", control::describe(e));
      } else {
        spdlog::info("serve: {}", control::describe(e));
      }
      record_outcome(e);
      Json event = {{"type", "event"},
                    {"kind", control::to_string(e.kind)},
                    {"cycle", e.cycle},
                    {"t_s", e.t_s},
                    {"phase", control::phase_name(e.phase)},
                    {"motion_id", e.motion_id},
                    {"step", e.step},
                    {"message", e.message.data()}};
      if (e.kind == control::EventKind::phase_changed) {
        event["previous_phase"] = control::phase_name(e.previous_phase);
        event["duration_s"] = e.duration_s;
      }
      if (e.fault != control::FaultReason::none) {
        event["fault"] = control::to_string(e.fault);
      }
      if (e.kind == control::EventKind::sequence_failed) {
        event["failure"] = control::to_string(e.failure);
      }
      out.push_back(std::move(event));
    }
  }

  void record_outcome(const control::Event& e) {
    std::optional<Outcome> o;
    switch (e.kind) {
      case control::EventKind::sequence_done:
        o = Outcome{Outcome::Kind::done, {}};
        break;
      case control::EventKind::sequence_failed:
        o = Outcome{Outcome::Kind::failed, std::string("the motion failed in ") +
                                               control::phase_name(e.phase) + ": " +
                                               control::to_string(e.failure)};
        break;
      case control::EventKind::motion_rejected:
        o = Outcome{Outcome::Kind::rejected, std::string("refused: ") + e.message.data()};
        break;
      case control::EventKind::stop_requested:
        o = Outcome{Outcome::Kind::stopped, "stopped"};
        break;
      case control::EventKind::fault_latched:
        o = Outcome{Outcome::Kind::failed, std::string("fault: ") + e.message.data()};
        break;
      default:
        break;
    }
    if (o && e.motion_id != 0) {
      std::lock_guard<std::mutex> lock(jobs_mutex_);
      outcomes_.emplace(e.motion_id, *o);  // the first word on a motion counts
      jobs_cv_.notify_all();
    }
  }

  // ------------------------------------------------------------------ jobs
  template <typename F>
  void with_controller(F&& f) {
    std::lock_guard<std::mutex> lock(session_mutex_);
    if (!controller_) {
      throw RequestError(409, "not enabled: POST /api/v1/enable first");
    }
    f(*controller_);
  }

  control::ControllerStatus controller_status_or_throw() {
    std::lock_guard<std::mutex> lock(session_mutex_);
    if (!controller_) {
      throw RequestError(409, "not enabled: POST /api/v1/enable first");
    }
    return controller_->status();
  }

  std::uint64_t queue(Job job) {
    std::lock_guard<std::mutex> lock(jobs_mutex_);
    if (queue_.size() >= options_.max_queued_jobs) {
      throw RequestError(429, std::to_string(queue_.size()) +
                                  " jobs are queued, the most there may be: wait for one to "
                                  "end, or POST /api/v1/stop");
    }
    job.id = ++next_job_;
    job.created_s = now_s();
    const std::uint64_t id = job.id;
    jobs_.emplace(id, std::move(job));
    queue_.push_back(id);
    while (jobs_.size() > 1000 && jobs_.begin()->second.state != "queued" &&
           jobs_.begin()->second.state != "running") {
      jobs_.erase(jobs_.begin());
    }
    jobs_cv_.notify_all();
    return id;
  }

  std::size_t cancel_queued(const std::string& why) {
    std::vector<Json> events;
    std::size_t n = 0;
    {
      std::lock_guard<std::mutex> lock(jobs_mutex_);
      for (const std::uint64_t id : queue_) {
        Job& job = jobs_.at(id);
        job.state = "cancelled";
        job.error = why;
        job.finished_s = now_s();
        events.push_back(job_event(job));
        ++n;
      }
      queue_.clear();
      cancel_running_ = true;
      jobs_cv_.notify_all();
    }
    for (const Json& e : events) {
      broadcast_event(e);
    }
    return n;
  }

  static Json job_event(const Job& job) {
    return Json{{"type", "event"},
                {"kind", "job"},
                {"id", job.id},
                {"job_kind", job.kind},
                {"state", job.state},
                {"result", job.result},
                {"error", job.error.empty() ? Json(nullptr) : Json(job.error)}};
  }

  void worker_main() {
    control::install_signal_stack();  // planning runs here: a crash still stops the drives
    for (;;) {
      std::uint64_t id = 0;
      Job job;
      {
        std::unique_lock<std::mutex> lock(jobs_mutex_);
        jobs_cv_.wait(lock, [this] { return !running_.load() || !queue_.empty(); });
        if (!running_.load()) {
          return;
        }
        id = queue_.front();
        queue_.pop_front();
        Job& stored = jobs_.at(id);
        stored.state = "running";
        stored.started_s = now_s();
        job = stored;
        running_job_.store(id);
        cancel_running_ = false;
      }
      broadcast_event(job_event(job));
      std::string state = "done";
      Json result = nullptr;
      std::string error;
      try {
        result = run_job(job);
      } catch (const JobCancelled& e) {
        state = "cancelled";
        error = e.what();
      } catch (const JobFailure& e) {
        state = "failed";
        error = e.what();
        result = e.result;
      } catch (const std::exception& e) {
        state = "failed";
        error = e.what();
      }
      Job finished;
      {
        std::lock_guard<std::mutex> lock(jobs_mutex_);
        Job& stored = jobs_.at(id);
        stored.state = state;
        stored.result = result;
        stored.error = error;
        stored.finished_s = now_s();
        finished = stored;
        running_job_.store(0);
      }
      spdlog::info("serve: job {} ({}) {}{}", id, finished.kind, state,
                   error.empty() ? "" : ": " + error);
      broadcast_event(job_event(finished));
    }
  }

  /// Waits until the controller is at rest with no motion pending and no jog running.
  control::ControllerStatus wait_ready() {
    const auto until = Clock::now() + std::chrono::seconds(10);
    for (;;) {
      control::ControllerStatus s;
      try {
        s = controller_status_or_throw();
      } catch (const RequestError& e) {
        throw JobFailure(e.what());
      }
      if (s.fault.latched()) {
        throw JobFailure(std::string("fault latched: ") + s.fault.message.data());
      }
      if (s.at_rest() && !jog_.active() && s.last_finished_id >= s.motion_id) {
        return s;
      }
      if (Clock::now() > until) {
        throw JobFailure(jog_.active() ? "jogging: the job waits for the jog to end"
                                       : "the arm did not come to rest");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  void check_cancel() {
    std::lock_guard<std::mutex> lock(jobs_mutex_);
    if (cancel_running_) {
      throw JobCancelled("cancelled before it moved");
    }
  }

  /// Submits under the session lock; the id of the motion.
  template <typename Motion>
  std::uint64_t submit(const Motion& motion) {
    check_cancel();
    control::SubmitResult r;
    {
      std::lock_guard<std::mutex> lock(session_mutex_);
      if (!controller_) {
        throw JobFailure("disabled");
      }
      r = controller_->submit(motion);
    }
    if (!r.ok()) {
      throw JobFailure(std::string("submit refused: ") + r.error);
    }
    return r.id;
  }

  /// Waits for the outcome of motion `id` (loop time bound: duration + margin).
  Outcome wait_motion(std::uint64_t id, double timeout_s) {
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    std::unique_lock<std::mutex> lock(jobs_mutex_);
    for (;;) {
      if (const auto it = outcomes_.find(id); it != outcomes_.end()) {
        Outcome o = it->second;
        outcomes_.erase(it);
        return o;
      }
      if (!running_.load()) {
        return Outcome{Outcome::Kind::stopped, "serve is stopping"};
      }
      if (Clock::now() > until) {
        return Outcome{Outcome::Kind::failed, "timed out waiting for the motion to end"};
      }
      jobs_cv_.wait_for(lock, std::chrono::milliseconds(20));
      lock.unlock();
      bool gone = false;
      {
        std::lock_guard<std::mutex> session(session_mutex_);
        gone = !controller_ && !disabling_;
      }
      lock.lock();
      if (gone && outcomes_.find(id) == outcomes_.end()) {
        return Outcome{Outcome::Kind::stopped, "disabled while the motion ran"};
      }
    }
  }

  void finish_motion(const Outcome& o, Json result) {
    switch (o.kind) {
      case Outcome::Kind::done:
        return;
      case Outcome::Kind::stopped:
        throw JobCancelled(o.message);
      case Outcome::Kind::failed:
      case Outcome::Kind::rejected:
        throw JobFailure(o.message, std::move(result));
    }
  }

  Json pose_result(const control::ControllerStatus& s) {
    const kinematics::Pose tcp = kinematics::forward(robot_.model, s.q);
    return Json{{"joints", json_vec(s.q)},
                {"command", json_vec(s.q_cmd)},
                {"tcp",
                 {{"xyz", json_vec(tcp.translation())},
                  {"rpy", json_vec(kinematics::rpy_from_rotation(tcp.rotation()))}}}};
  }

  Json run_job(const Job& job) {
    const control::ControllerStatus s = wait_ready();
    const double period = controller_config_.period_s();
    if (job.kind == "move") {
      const MoveRequest m = parse_move(job.request, robot_.model.limits);
      const double speed = guard_.speed_fraction(m.speed_pct / 100.0);
      control::Trajectory trajectory;
      if (m.type == MoveRequest::Type::lin_pose) {
        kinematics::Pose target = kinematics::Pose::Identity();
        target.translation() = m.xyz_m;
        target.linear() =
            kinematics::rotation_from_rpy(m.rpy_rad.x(), m.rpy_rad.y(), m.rpy_rad.z());
        control::LinPlan plan = control::plan_lin(robot_.model, s.q_cmd, target, speed, period);
        if (plan.status != control::PlanStatus::ok) {
          throw JobFailure("LIN refused: " + plan.reason);
        }
        trajectory = std::move(plan.trajectory);
      } else {
        kinematics::JointVector goal = m.joints;
        if (m.type == MoveRequest::Type::ptp_pose) {
          kinematics::Pose target = kinematics::Pose::Identity();
          target.translation() = m.xyz_m;
          target.linear() =
              kinematics::rotation_from_rpy(m.rpy_rad.x(), m.rpy_rad.y(), m.rpy_rad.z());
          kinematics::IkResult ik;
          const kinematics::IkStatus status =
              kinematics::inverse(robot_.model, target, s.q_cmd, ik);
          const std::optional<int> best =
              status == kinematics::IkStatus::ok
                  ? kinematics::select_nearest(robot_.model, ik, s.q_cmd)
                  : std::nullopt;
          if (!best) {
            throw JobFailure(status == kinematics::IkStatus::unreachable
                                 ? "pose unreachable (the wrist centre is out of reach)"
                                 : "no IK solution within the joint limits");
          }
          goal = ik.solutions[static_cast<std::size_t>(*best)].q;
        }
        control::JointState start;
        start.q = s.q_cmd;
        const control::PlanStatus planned =
            control::plan_ptp(robot_.model.limits, start, goal, speed, trajectory);
        if (planned != control::PlanStatus::ok) {
          throw JobFailure(std::string("PTP refused: ") + control::to_string(planned));
        }
      }
      if (const auto refusal = guard_.check(trajectory, s)) {
        throw JobFailure(refusal->message, refusal->detail);  // before any motion
      }
      const double duration = trajectory.duration_s();
      const std::uint64_t id = submit(trajectory);
      const Outcome o = wait_motion(id, duration + 10.0);
      const control::ControllerStatus after = controller_status_or_throw();
      Json result = pose_result(after);
      result["duration_s"] = duration;
      finish_motion(o, result);
      return result;
    }
    if (job.kind == "gripper") {
      const bool close = parse_gripper(job.request);
      check_cancel();
      hal::GripperCommand command;
      command.action = close ? hal::GripperAction::close : hal::GripperAction::open;
      with_controller([&](control::Controller& c) {
        if (!c.command_gripper(command)) {
          throw JobFailure("command ring full");
        }
      });
      // Done when the fingers have moved and stopped (the state's `done` may still be that of
      // the previous action for a few cycles).
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      const auto until = Clock::now() + std::chrono::seconds(10);
      control::ControllerStatus g = controller_status_or_throw();
      while (!g.gripper.done && Clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        g = controller_status_or_throw();
      }
      Json result = {{"width", g.gripper.opening_m}, {"holding", g.gripper.holding}};
      if (!g.gripper.done) {
        throw JobFailure("the gripper did not finish within 10 s", result);
      }
      return result;
    }
    // pick-place
    const PickPlaceRequest p = parse_pick_place(job.request);
    const control::PickPlacePlan plan =
        control::plan_pick_place(robot_, scene_, p.target_m, s.q_cmd, p.speed_pct / 100.0, period);
    if (!plan.ok) {
      throw JobFailure(
          "refused in " + std::string(control::phase_name(plan.failed_phase)) + ": " + plan.reason,
          Json{{"placed", false}, {"refused", true}});
    }
    const double duration = plan.sequence.motion_duration_s();
    const std::uint64_t id = submit(plan.sequence);
    const auto started = Clock::now();
    const Outcome o = wait_motion(id, duration + 30.0);
    const double cycle_time = std::chrono::duration<double>(Clock::now() - started).count();
    Json result = {{"placed", false},
                   {"refused", false},
                   {"cycle_time_s", cycle_time},
                   {"route", plan.via_used ? "via" : "direct"},
                   {"planning_time_s", plan.planning_time_s},
                   {"target", json_vec(p.target_m)}};
    finish_motion(o, result);
    // Let the cylinder settle in the bin before judging (as run_pick_place does).
    std::this_thread::sleep_for(std::chrono::duration<double>(scene_.task.settle_time_s));
    ObjectTruth truth;
    {
      std::lock_guard<std::mutex> lock(truth_mutex_);
      truth = backend_.object_truth();
    }
    result["placement_measured"] = truth.known;
    if (!truth.known) {
      result["object_final"] = nullptr;
      return result;  // the sequence completed; the backend cannot tell where the part is
    }
    result["object_final"] = json_vec(truth.position_m);
    result["placed"] = control::inside_bin(scene_.bin, truth.position_m);
    if (!result["placed"].get<bool>()) {
      throw JobFailure("the sequence completed but the part is not in the bin", result);
    }
    return result;
  }

  const config::RobotConfig& robot_;
  const config::ControllerConfig controller_config_;
  const config::SceneConfig& scene_;
  SessionBackend& backend_;
  const ServerOptions options_;
  JogHook jog_;
  detail::MotionGuard guard_;
  SceneJogGuard jog_guard_;
  control::CycleHookChain hooks_;
  const Clock::time_point start_;
  std::string token_;
  std::string token_path_;
  AccessPolicy policy_;
  std::string www_real_;  // the page folder, resolved

  mg_context* ctx_ = nullptr;
  bool library_ = false;
  int port_ = 0;
  bool stopped_ = false;
  std::atomic<bool> running_{false};
  std::thread pump_;
  std::thread streamer_;
  std::thread worker_;

  std::mutex session_mutex_;  // controller_, last_status_, sessions_, disabling_; ring producer
  std::unique_ptr<control::Controller> controller_;
  control::ControllerStatus last_status_{};
  int sessions_ = 0;
  bool disabling_ = false;
  Json loop_cache_ = nullptr;
  Clock::time_point loop_stamp_{};
  std::mutex truth_mutex_;
  std::mutex jog_mutex_;

  std::mutex jobs_mutex_;
  std::condition_variable jobs_cv_;
  std::map<std::uint64_t, Job> jobs_;
  std::deque<std::uint64_t> queue_;
  std::map<std::uint64_t, Outcome> outcomes_;
  std::uint64_t next_job_ = 0;
  std::atomic<std::uint64_t> running_job_{0};
  bool cancel_running_ = false;

  std::mutex ws_mutex_;
  std::vector<std::shared_ptr<WsClient>> clients_;
};

Server::Server(const config::RobotConfig& robot, const config::ControllerConfig& controller,
               const config::SceneConfig& scene, SessionBackend& backend, ServerOptions options)
    : impl_(std::make_unique<Impl>(robot, controller, scene, backend, std::move(options))) {}
Server::~Server() = default;
void Server::start() {
  impl_->start();
}
void Server::enable() {
  impl_->enable();
}
void Server::disable() {
  impl_->disable();
}
void Server::stop() {
  impl_->stop();
}
int Server::port() const noexcept {
  return impl_->port();
}
Json Server::status_json() const {
  return impl_->status_json();
}
std::string Server::token_file() const {
  return impl_->token_file();
}

}  // namespace kr210::server
