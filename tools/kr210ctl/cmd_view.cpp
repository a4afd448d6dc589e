// kr210ctl view: a 3D replay of a run in the browser. The page (tools/viewer, bundled by
// tools/viewer/build into build/viewer/viewer.html) is filled with the robot geometry of the
// robot config, the scene of the scene config and the telemetry downsampled for size, then either
// written as one self-contained HTML file (--out) or served on 127.0.0.1 until Ctrl-C. The runs of
// a pick-and-place file (FILE.runs.json, else the run columns) go in too: the page marks them on
// its time bar and shows each run's result (placed, or why not).
#include "../plot/telemetry_csv.hpp"
#include "../plot/telemetry_runs.hpp"
#include "command.hpp"
#include "kr210/config/collision_model.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/phase.hpp"
#include "numbers.hpp"
#include "telemetry_input.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace kr210::cli {
namespace {

namespace fs = std::filesystem;

struct ViewOptions {
  std::string telemetry;
  std::string out;  // write this HTML file instead of serving
  std::string page;
  std::string config;
  std::string scene;
  int port = 8210;
  double rate_hz = 50.0;
};

/// Builds a JSON document by appending; numbers are written with a fixed number of significant
/// digits (enough for 0.1 mm and 1e-5 rad), never NaN (the telemetry reader rejects non-finite).
class Json {
 public:
  Json& raw(const std::string& text) {
    text_ += text;
    return *this;
  }
  Json& key(const char* name) {
    comma();
    text_ += '"';
    text_ += name;
    text_ += "\":";
    first_ = true;  // the value that follows needs no comma
    return *this;
  }
  Json& open(char bracket) {
    comma();
    text_ += bracket;
    first_ = true;
    return *this;
  }
  Json& close(char bracket) {
    text_ += bracket;
    first_ = false;
    return *this;
  }
  Json& number(double value, int digits = 7) {
    comma();
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
    text_ += buffer;
    return *this;
  }
  /// A string of plain characters (names, file names); quotes, backslashes, control characters
  /// and '<' are escaped, so the text is also safe inside an HTML <script> element.
  Json& string(const std::string& value) {
    comma();
    text_ += '"';
    for (const char c : value) {
      if (c == '"' || c == '\\') {
        text_ += '\\';
        text_ += c;
      } else if (static_cast<unsigned char>(c) < 0x20 || c == '<' || c == '>' || c == '&') {
        char buffer[8];
        std::snprintf(buffer, sizeof buffer, "\\u%04x", static_cast<unsigned char>(c));
        text_ += buffer;
      } else {
        text_ += c;
      }
    }
    text_ += '"';
    return *this;
  }
  Json& vec(const Eigen::Vector3d& v) {
    open('[');
    number(v.x()).number(v.y()).number(v.z());
    return close(']');
  }
  const std::string& text() const { return text_; }

 private:
  void comma() {
    if (!first_)
      text_ += ',';
    first_ = false;
  }
  std::string text_;
  bool first_ = true;
};

/// Rows kept for the replay: one per 1/rate_hz [s], every phase change, and the last row.
std::vector<std::size_t> replay_rows(const telemetry::Table& table, double rate_hz) {
  const auto& t = table.column("t_s");
  const auto& phase = table.column("phase");
  // The last row of each run too: else the replay would blend one run's end into the next one.
  const std::vector<double>* run = table.has("run") ? &table.column("run") : nullptr;
  std::vector<std::size_t> keep;
  const double step = 1.0 / rate_hz;
  double next = t.front();
  for (std::size_t i = 0; i < t.size(); ++i) {
    const bool phase_change = (i > 0 && phase[i] != phase[i - 1]) ||
                              (run != nullptr && i + 1 < t.size() && (*run)[i + 1] != (*run)[i]);
    if (t[i] >= next - 1e-9 || phase_change || i + 1 == t.size()) {
      keep.push_back(i);
      if (t[i] >= next - 1e-9)
        next += step * std::max(1.0, std::floor((t[i] - next) / step + 1e-9) + 1.0);
    }
  }
  return keep;
}

std::string build_data(const ViewOptions& options, const telemetry::Table& table,
                       const config::RobotConfig& robot, const config::SceneConfig& scene) {
  Json j;
  j.open('{');
  j.key("version").number(1);
  j.key("source").string(fs::path(options.telemetry).filename().string());
  j.key("robot").open('{');
  j.key("joints").open('[');
  for (int k = 0; k < 6; ++k) {
    const auto& joint = robot.urdf_joints[static_cast<std::size_t>(k)];
    j.open('{');
    j.key("name").string(joint.name);
    j.key("origin").vec(joint.origin_m);
    j.key("axis").vec(joint.axis);
    j.key("lower").number(robot.model.limits.lower_rad[k]);
    j.key("upper").number(robot.model.limits.upper_rad[k]);
    j.close('}');
  }
  j.close(']');
  j.key("gripper_joint").open('{').key("origin").vec(robot.urdf_joints[6].origin_m).close('}');
  const auto& g = robot.gripper;
  j.key("gripper").open('{');
  j.key("base_box").vec(g.base_box_m);
  j.key("finger_box").vec(g.finger_box_m);
  j.key("right_finger_origin").vec(g.right_finger_origin_m);
  j.key("left_finger_origin").vec(g.left_finger_origin_m);
  j.key("gap_at_zero").number(g.gap_at_zero_m);
  j.close('}');
  j.close('}');

  j.key("scene").open('{');
  j.key("shelf").open('{').key("boxes").open('[');
  for (const auto& box : scene.shelf.boxes()) {
    j.open('{');
    j.key("center").vec(box.center_m);
    j.key("size").vec(box.size_m);
    j.close('}');
  }
  j.close(']').close('}');
  const auto& bin = scene.bin;
  j.key("bin").open('{');
  j.key("center").vec(Eigen::Vector3d(bin.center_xy_m.x(), bin.center_xy_m.y(), bin.bottom_z_m));
  j.key("outer_radius").number(bin.outer_radius_m);
  j.key("inner_radius").number(bin.inner_radius_m);
  j.key("z_min").number(0.0);
  j.key("height").number(bin.height_m);
  j.key("floor").number(bin.floor_thickness_m);
  j.close('}');
  j.key("cylinder").open('{');
  j.key("radius").number(scene.target.radius_m);
  j.key("length").number(scene.target.length_m);
  j.close('}');
  // scene.yaml `obstacles:` (the same layout as GET /api/v1/model's, pendant_page.hpp).
  j.key("obstacles").open('[');
  for (const auto& o : scene.obstacles) {
    const bool is_box = o.shape.kind == config::ShapeKind::box;
    const Eigen::Quaterniond r(o.shape.pose.rotation());
    j.open('{');
    j.key("name").string(o.name);
    j.key("shape").string(is_box ? "box" : "cylinder");
    j.key("center").vec(o.shape.pose.translation());
    j.key("quat_xyzw").open('[').number(r.x()).number(r.y()).number(r.z()).number(r.w()).close(']');
    if (is_box) {
      j.key("size").vec(o.shape.size_m);
    } else {
      j.key("radius").number(o.shape.radius_m);
      j.key("length").number(o.shape.length_m);
    }
    j.close('}');
  }
  j.close(']');
  j.close('}');

  j.key("phases").open('[');
  for (int p = 0; p < control::kPhaseCount; ++p)
    j.string(control::phase_name(static_cast<control::Phase>(p)));
  j.close(']');

  j.key("runs").open('[');
  for (const auto& r : telemetry::runs_of(table, options.telemetry)) {
    j.open('{');
    j.key("run").number(r.run);
    j.key("t_start").number(r.t_start_s, 12);
    j.key("t_end").number(r.t_end_s, 12);
    j.key("result").string(telemetry::run_result_name(r.result));
    j.key("summary").string(r.summary());
    j.key("spawn").number(r.spawn);
    j.close('}');
  }
  j.close(']');

  const auto rows = replay_rows(table, options.rate_hz);
  const auto series = [&](const char* name, const std::vector<const std::vector<double>*>& cols,
                          int digits) {
    j.key(name).open('[');
    for (const std::size_t i : rows)
      for (const auto* col : cols)
        j.number((*col)[i], digits);
    j.close(']');
  };
  const auto joints = [&](const char* group) {
    std::vector<const std::vector<double>*> cols;
    for (int k = 1; k <= 6; ++k)
      cols.push_back(&table.joint(group, k));
    return cols;
  };
  j.key("telemetry").open('{');
  series("t", {&table.column("t_s")}, 9);
  series("phase", {&table.column("phase")}, 3);
  series("safety", {&table.column("safety")}, 3);
  series("holding", {&table.column("gripper_holding")}, 3);
  series("opening", {&table.column("gripper_opening_m")}, 5);
  series("q", joints("q"), 6);
  series("q_cmd", joints("q_cmd"), 6);
  std::vector<const std::vector<double>*> obj;
  for (const char* name : {"obj_x", "obj_y", "obj_z", "obj_qx", "obj_qy", "obj_qz", "obj_qw"})
    obj.push_back(&table.column(name));
  series("obj", obj, 6);
  j.close('}');
  j.close('}');
  return j.text();
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw std::runtime_error(path.string() + ": cannot read");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

/// The bundled page: --page, else $KR210_VIEWER_PAGE, else build/viewer/viewer.html found from the
/// executable (build/<preset>/tools/kr210ctl) or the source tree.
fs::path find_page(const std::string& option) {
  if (!option.empty())
    return option;
  if (const char* env = std::getenv("KR210_VIEWER_PAGE"); env != nullptr && *env != '\0')
    return env;
  std::vector<fs::path> candidates;
  std::error_code error;
  const auto exe = fs::read_symlink("/proc/self/exe", error);
  if (!error)
    candidates.push_back(exe.parent_path().parent_path().parent_path() / "viewer" / "viewer.html");
  candidates.push_back(fs::path(KR210_SOURCE_DIR) / "build" / "viewer" / "viewer.html");
  for (const auto& candidate : candidates)
    if (fs::exists(candidate))
      return candidate;
  throw std::runtime_error("the replay page is not built (looked for " +
                           candidates.back().string() +
                           "): run tools/viewer/build (needs node and npm), or pass --page FILE");
}

std::string fill_page(const std::string& page, const fs::path& page_path, const std::string& data) {
  const std::string marker = "<!--KR210_DATA-->";
  const auto at = page.find(marker);
  if (at == std::string::npos)
    throw UsageError(page_path.string() +
                     ": no data marker; rebuild the page with tools/viewer/build");
  return page.substr(0, at) + "<script id=\"kr210-data\" type=\"application/json\">" + data +
         "</script>" + page.substr(at + marker.size());
}

volatile std::sig_atomic_t view_stop_requested = 0;
void on_view_stop_signal(int) {
  view_stop_requested = 1;
}

bool send_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t sent = ::send(fd, data, size, MSG_NOSIGNAL);
    if (sent < 0 && errno == EINTR)
      continue;
    if (sent <= 0)
      return false;
    data += sent;
    size -= static_cast<std::size_t>(sent);
  }
  return true;
}

/// Answers one connection: GET or HEAD of / (the page); everything else is 404 or 405.
void answer(int fd, const std::string& html) {
  // Bounded: a request head of at most 8 KiB within 2 s, else the connection is dropped.
  constexpr std::size_t kMaxHead = 8192;
  std::string head;
  char buffer[2048];
  while (head.find("\r\n\r\n") == std::string::npos && head.size() < kMaxHead) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 2000) <= 0)
      return;
    const ssize_t got = ::recv(fd, buffer, sizeof buffer, 0);
    if (got <= 0)
      return;
    head.append(buffer, static_cast<std::size_t>(got));
  }
  const auto line_end = head.find("\r\n");
  std::istringstream request(head.substr(0, line_end));
  std::string method;
  std::string target;
  request >> method >> target;
  std::string status = "200 OK";
  std::string body = html;
  std::string type = "text/html; charset=utf-8";
  if (method != "GET" && method != "HEAD") {
    status = "405 Method Not Allowed";
    body = "only GET\n";
    type = "text/plain";
  } else if (target != "/" && target != "/index.html" && target.rfind("/?", 0) != 0 &&
             target.rfind("/index.html?", 0) != 0) {
    status = "404 Not Found";
    body = "not found\n";
    type = "text/plain";
  }
  std::string response = "HTTP/1.1 " + status + "\r\nContent-Type: " + type +
                         "\r\nContent-Length: " + std::to_string(body.size()) +
                         "\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n"
                         "Connection: close\r\n\r\n";
  if (method != "HEAD")
    response += body;
  send_all(fd, response.data(), response.size());
}

int serve(const std::string& html, int port) {
  const int listener = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listener < 0)
    throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  const auto closer = std::unique_ptr<int, void (*)(int*)>(new int(listener), [](int* fd) {
    ::close(*fd);
    delete fd;
  });
  const int yes = 1;
  ::setsockopt(listener, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);  // loopback only: never on the network
  if (::bind(listener, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0)
    throw std::runtime_error("cannot listen on 127.0.0.1:" + std::to_string(port) + " (" +
                             std::strerror(errno) + "); pick another with --port N");
  if (::listen(listener, 8) != 0)
    throw std::runtime_error(std::string("listen: ") + std::strerror(errno));
  socklen_t length = sizeof address;
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&address), &length);

  struct sigaction action {};
  action.sa_handler = on_view_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: poll returns EINTR and the loop sees the flag
  struct sigaction old_int {};
  struct sigaction old_term {};
  ::sigaction(SIGINT, &action, &old_int);
  ::sigaction(SIGTERM, &action, &old_term);
  std::printf("serving the replay on http://127.0.0.1:%d/ (Ctrl-C stops)\n",
              ntohs(address.sin_port));
  std::fflush(stdout);

  std::size_t served = 0;
  while (view_stop_requested == 0) {
    pollfd p{listener, POLLIN, 0};
    const int ready = ::poll(&p, 1, 250);
    if (ready <= 0)
      continue;
    const int client = ::accept4(listener, nullptr, nullptr, SOCK_CLOEXEC);
    if (client < 0)
      continue;
    answer(client, html);
    ::shutdown(client, SHUT_WR);
    ::close(client);
    ++served;
  }
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  std::printf("stopped after %zu connections\n", served);
  return kExitOk;
}

int run_view(const ViewOptions& options) {
  const auto table = read_telemetry_input(options.telemetry);
  const auto robot =
      config::load_robot(options.config.empty() ? config::default_robot_path() : options.config);
  const auto scene = config::load_scene(
      options.scene.empty() ? config::default_scene_path() : options.scene, robot);
  const fs::path page_path = find_page(options.page);
  const std::string html =
      fill_page(read_text(page_path), page_path, build_data(options, table, robot, scene));
  if (!options.out.empty()) {
    std::ofstream out(options.out, std::ios::binary);
    if (!out || !(out << html))
      throw std::runtime_error(options.out + ": cannot write");
    std::printf("replay: %s (%zu KiB)\n", options.out.c_str(), html.size() / 1024);
    return kExitOk;
  }
  return serve(html, options.port);
}

const Registrar cmd_view_registrar{
    "view", "Replay a telemetry file in 3D in the browser (serves 127.0.0.1 or writes --out)",
    [](CLI::App& app) -> Runner {
      auto options = std::make_shared<ViewOptions>();
      app.add_option("telemetry", options->telemetry, "Telemetry CSV (kr210ctl --telemetry)")
          ->required()
          ->check(CLI::ExistingFile);
      app.add_option("--port", options->port, "Port on 127.0.0.1 (0: any free port)")
          ->check(integer_in(0, 65535));
      app.add_option("--out", options->out, "Write one self-contained HTML file instead");
      app.add_option("--rate", options->rate_hz, "Replay samples per second [Hz]")
          ->check(real_in(1.0, 1000.0, "Hz"));
      app.add_option("--config", options->config, "Robot config (geometry)")
          ->check(CLI::ExistingFile);
      app.add_option("--scene", options->scene, "Scene config (shelf, bin, cylinder)")
          ->check(CLI::ExistingFile);
      app.add_option("--page", options->page,
                     "Bundled page (default: build/viewer/viewer.html from tools/viewer/build)")
          ->check(CLI::ExistingFile);
      return [options] { return run_view(*options); };
    }};

}  // namespace
}  // namespace kr210::cli
