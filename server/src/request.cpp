#include "kr210/server/request.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace kr210::server {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string type_name(const Json& v) {
  return v.type_name();
}

/// Number at `key` of `body`, finite, within [lo, hi]; `fallback` if absent (required when
/// fallback is NaN).
double number(const Json& body, const char* key, double lo, double hi, double fallback) {
  const auto it = body.find(key);
  if (it == body.end()) {
    if (std::isnan(fallback)) {
      throw RequestError(400, std::string("missing \"") + key + "\"");
    }
    return fallback;
  }
  if (!it->is_number()) {
    throw RequestError(400, std::string("\"") + key + "\" must be a number, got " + type_name(*it));
  }
  const double v = it->get<double>();
  if (!std::isfinite(v) || v < lo || v > hi) {
    char text[160];
    std::snprintf(text, sizeof text, "\"%s\" = %g outside %g..%g", key, v, lo, hi);
    throw RequestError(400, text);
  }
  return v;
}

/// A fixed-length array of finite numbers at `key`, each within [lo, hi].
template <int N>
Eigen::Matrix<double, N, 1> vector(const Json& object, const char* key, double lo, double hi) {
  const auto it = object.find(key);
  if (it == object.end()) {
    throw RequestError(400, std::string("missing \"") + key + "\"");
  }
  if (!it->is_array() || it->size() != static_cast<std::size_t>(N)) {
    throw RequestError(
        400, std::string("\"") + key + "\" must be an array of " + std::to_string(N) + " numbers");
  }
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i) {
    const Json& v = (*it)[static_cast<std::size_t>(i)];
    if (!v.is_number()) {
      throw RequestError(400, std::string("\"") + key + "\"[" + std::to_string(i) +
                                  "] must be a number, got " + type_name(v));
    }
    out[i] = v.get<double>();
    if (!std::isfinite(out[i]) || out[i] < lo || out[i] > hi) {
      char text[160];
      std::snprintf(text, sizeof text, "\"%s\"[%d] = %g outside %g..%g", key, i, out[i], lo, hi);
      throw RequestError(400, text);
    }
  }
  return out;
}

std::string string_at(const Json& body, const char* key) {
  const auto it = body.find(key);
  if (it == body.end()) {
    throw RequestError(400, std::string("missing \"") + key + "\"");
  }
  if (!it->is_string()) {
    throw RequestError(400, std::string("\"") + key + "\" must be a string, got " + type_name(*it));
  }
  return it->get<std::string>();
}

}  // namespace

const std::vector<Route>& routes() {
  static const std::vector<Route> table = {
      {"GET", "/api/v1/status", "controller state"},
      {"GET", "/api/v1/model", "robot and scene geometry, for drawing (the pendant)"},
      {"POST", "/api/v1/enable", "bring the loop up, drives enabled"},
      {"POST", "/api/v1/disable", "controlled stop, drives disabled"},
      {"POST", "/api/v1/acknowledge", "clear the latched fault"},
      {"POST", "/api/v1/stop", "stop the motion and the jog, cancel queued jobs"},
      {"POST", "/api/v1/move", "queue a PTP (joints or pose) or LIN (pose) move"},
      {"POST", "/api/v1/jog", "jog an axis or the TCP (dead-man: renew within 200 ms)"},
      {"POST", "/api/v1/gripper", "queue a gripper open or close"},
      {"POST", "/api/v1/pick-place", "queue a pick-and-place at a target position"},
      {"GET", "/api/v1/jobs", "all jobs"},
      {"GET", "/api/v1/jobs/{id}", "one job"},
      {"GET", "/api/v1/stream", "WebSocket: state and events"},
      {"POST", "/api/v1/debug/fault", "test only (serve --debug-api): latch a real command fault"},
  };
  return table;
}

const Route* match_route(std::string_view method, std::string_view path, std::string& id) {
  bool path_known = false;
  for (const Route& r : routes()) {
    const std::string_view pattern = r.path;
    bool match = false;
    if (const auto brace = pattern.find("{id}"); brace != std::string_view::npos) {
      const std::string_view prefix = pattern.substr(0, brace);
      if (path.size() > prefix.size() && path.substr(0, prefix.size()) == prefix &&
          path.find('/', prefix.size()) == std::string_view::npos) {
        match = true;
        id = std::string(path.substr(prefix.size()));
      }
    } else {
      match = path == pattern;
    }
    if (!match) {
      continue;
    }
    path_known = true;
    if (method == r.method) {
      return &r;
    }
  }
  if (path_known) {
    throw RequestError(405,
                       "method " + std::string(method) + " not allowed on " + std::string(path));
  }
  return nullptr;
}

Json parse_body(std::string_view body, std::size_t max_bytes) {
  if (body.size() > max_bytes) {
    throw RequestError(413, "request body of " + std::to_string(body.size()) +
                                " bytes exceeds the limit of " + std::to_string(max_bytes));
  }
  if (body.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    return Json::object();
  }
  Json parsed = Json::parse(body, nullptr, false);
  if (parsed.is_discarded()) {
    throw RequestError(400, "the body is not valid JSON");
  }
  if (!parsed.is_object()) {
    throw RequestError(400, "the body must be a JSON object, got " + type_name(parsed));
  }
  return parsed;
}

MoveRequest parse_move(const Json& body, const kinematics::JointLimits& limits) {
  MoveRequest m;
  const std::string type = string_at(body, "type");
  if (type != "ptp" && type != "lin") {
    throw RequestError(400, "\"type\" must be \"ptp\" or \"lin\", got \"" + type + "\"");
  }
  m.speed_pct = number(body, "speed", 1.0, 100.0, 50.0);
  const bool has_joints = body.contains("joints");
  const bool has_pose = body.contains("pose");
  if (has_joints == has_pose) {
    throw RequestError(400, "give exactly one of \"joints\" and \"pose\"");
  }
  if (has_joints) {
    if (type == "lin") {
      throw RequestError(400, "a \"lin\" move takes a \"pose\", not \"joints\"");
    }
    m.type = MoveRequest::Type::ptp_joints;
    m.joints = vector<6>(body, "joints", -4.0 * kPi, 4.0 * kPi);
    for (int j = 0; j < 6; ++j) {
      if (m.joints[j] < limits.lower_rad[j] || m.joints[j] > limits.upper_rad[j]) {
        char text[200];
        std::snprintf(text, sizeof text,
                      "\"joints\"[%d] = %.6g rad outside joint %d's limits %.6g..%.6g rad", j,
                      m.joints[j], j + 1, limits.lower_rad[j], limits.upper_rad[j]);
        throw RequestError(400, text);
      }
    }
    return m;
  }
  const Json& pose = body.at("pose");
  if (!pose.is_object()) {
    throw RequestError(400, "\"pose\" must be an object {\"xyz\":[3],\"rpy\":[3]}");
  }
  m.type = type == "lin" ? MoveRequest::Type::lin_pose : MoveRequest::Type::ptp_pose;
  m.xyz_m = vector<3>(pose, "xyz", -10.0, 10.0);
  m.rpy_rad = vector<3>(pose, "rpy", -2.0 * kPi, 2.0 * kPi);
  return m;
}

JogRequest parse_jog(const Json& body) {
  JogRequest j;
  const std::string mode = string_at(body, "mode");
  if (mode == "stop") {
    j.mode = JogRequest::Mode::stop;
    return j;
  }
  if (mode == "joint") {
    j.mode = JogRequest::Mode::joint;
    j.axis = static_cast<int>(number(body, "axis", 0.0, 5.0, std::nan("")));
    if (body.at("axis").is_number_float() &&
        body.at("axis").get<double>() != static_cast<double>(j.axis)) {
      throw RequestError(400, "\"axis\" must be an integer 0..5");
    }
    j.speed_pct = number(body, "speed", -100.0, 100.0, std::nan(""));
    return j;
  }
  if (mode == "cartesian") {
    j.mode = JogRequest::Mode::cartesian;
    const std::string frame = body.contains("frame") ? string_at(body, "frame") : "base";
    if (frame != "base" && frame != "tool") {
      throw RequestError(400, "\"frame\" must be \"base\" or \"tool\", got \"" + frame + "\"");
    }
    j.tool_frame = frame == "tool";
    j.linear_pct = body.contains("linear") ? Eigen::Vector3d(vector<3>(body, "linear", -100, 100))
                                           : Eigen::Vector3d::Zero();
    j.angular_pct = body.contains("angular")
                        ? Eigen::Vector3d(vector<3>(body, "angular", -100, 100))
                        : Eigen::Vector3d::Zero();
    return j;
  }
  throw RequestError(400,
                     "\"mode\" must be \"joint\", \"cartesian\" or \"stop\", got \"" + mode + "\"");
}

bool parse_gripper(const Json& body) {
  const std::string action = string_at(body, "action");
  if (action != "open" && action != "close") {
    throw RequestError(400, "\"action\" must be \"open\" or \"close\", got \"" + action + "\"");
  }
  return action == "close";
}

PickPlaceRequest parse_pick_place(const Json& body) {
  PickPlaceRequest p;
  p.target_m = vector<3>(body, "target", -5.0, 5.0);
  p.speed_pct = number(body, "speed", 1.0, 100.0, 100.0);
  return p;
}

std::string query_value(std::string_view query, std::string_view key) {
  std::size_t pos = 0;
  while (pos <= query.size()) {
    const std::size_t end = std::min(query.find('&', pos), query.size());
    const std::string_view pair = query.substr(pos, end - pos);
    const std::size_t eq = pair.find('=');
    if (pair.substr(0, eq) == key) {
      return eq == std::string_view::npos ? std::string() : std::string(pair.substr(eq + 1));
    }
    pos = end + 1;
  }
  return {};
}

double parse_stream_rate(std::string_view query, double max_hz) {
  const std::string text = query_value(query, "rate");
  if (text.empty()) {
    return std::min(50.0, max_hz);
  }
  char* end = nullptr;
  const double hz = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(hz) || hz <= 0.0) {
    throw RequestError(400, "rate=" + text + ": give a positive number of Hz (up to " +
                                std::to_string(static_cast<int>(max_hz)) + ")");
  }
  return std::clamp(hz, 1.0, max_hz);
}

bool is_loopback(std::string_view a) {
  if (a == "::1") {
    return true;
  }
  if (a.substr(0, 7) == "::ffff:") {
    a.remove_prefix(7);
  }
  return a.substr(0, 4) == "127.";
}

Access check_access(std::string_view peer, std::string_view authorization,
                    std::string_view query_token, std::string_view token) {
  if (is_loopback(peer)) {
    return Access::granted;
  }
  std::string_view given;
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.substr(0, kBearer.size()) == kBearer) {
    given = authorization.substr(kBearer.size());
  } else if (!query_token.empty()) {
    given = query_token;
  } else {
    return Access::missing_token;
  }
  if (token.empty()) {
    return Access::wrong_token;  // no token configured: nothing non-local gets in
  }
  // Constant time in the token's length: no early exit on the first differing byte.
  unsigned diff = given.size() == token.size() ? 0U : 1U;
  for (std::size_t i = 0; i < token.size(); ++i) {
    const char g = i < given.size() ? given[i] : '\0';
    diff |= static_cast<unsigned>(static_cast<unsigned char>(g ^ token[i]));
  }
  return diff == 0 ? Access::granted : Access::wrong_token;
}

}  // namespace kr210::server
