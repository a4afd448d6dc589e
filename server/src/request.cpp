#include "kr210/server/request.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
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

/// A method or path for an error message, before the request gate has validated it: printable
/// ASCII kept, every other byte shown as '?', so the message is valid UTF-8 whatever came in.
std::string printable_ascii(std::string_view text) {
  std::string out(text.substr(0, 200));
  for (char& c : out) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u > 0x7e) {
      c = '?';
    }
  }
  return out;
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
    throw RequestError(
        405, "method " + printable_ascii(method) + " not allowed on " + printable_ascii(path));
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
  if (!valid_utf8(body)) {
    throw RequestError(400, "the body is not valid UTF-8");
  }
  check_nesting(body);  // before the parser: depth costs it stack and its destructor recursion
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
    throw RequestError(400, "rate=" + printable_ascii(text) +
                                ": give a positive number of Hz (up to " +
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
                    std::string_view query_token, std::string_view token, AuthMode mode) {
  if (mode == AuthMode::local && is_loopback(peer)) {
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
    return Access::wrong_token;  // no token configured: nothing that needs one gets in
  }
  // Constant time in the token's length: no early exit on the first differing byte.
  unsigned diff = given.size() == token.size() ? 0U : 1U;
  for (std::size_t i = 0; i < token.size(); ++i) {
    const char g = i < given.size() ? given[i] : '\0';
    diff |= static_cast<unsigned>(static_cast<unsigned char>(g ^ token[i]));
  }
  return diff == 0 ? Access::granted : Access::wrong_token;
}

bool valid_utf8(std::string_view text) noexcept {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t n = 0;
    std::uint32_t cp = 0;
    std::uint32_t min = 0;
    if ((c & 0xe0) == 0xc0) {
      n = 1;
      cp = c & 0x1fU;
      min = 0x80;
    } else if ((c & 0xf0) == 0xe0) {
      n = 2;
      cp = c & 0x0fU;
      min = 0x800;
    } else if ((c & 0xf8) == 0xf0) {
      n = 3;
      cp = c & 0x07U;
      min = 0x10000;
    } else {
      return false;  // a continuation byte first, or 0xf8..0xff
    }
    if (i + n >= text.size()) {
      return false;  // truncated
    }
    for (std::size_t k = 1; k <= n; ++k) {
      const auto b = static_cast<unsigned char>(text[i + k]);
      if ((b & 0xc0) != 0x80) {
        return false;
      }
      cp = (cp << 6) | (b & 0x3fU);
    }
    if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) {
      return false;
    }
    i += n + 1;
  }
  return true;
}

void check_nesting(std::string_view body, int max_depth) {
  int depth = 0;
  bool in_string = false;
  bool escaped = false;
  for (const char c : body) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        throw RequestError(400, "the body nests arrays and objects deeper than " +
                                    std::to_string(max_depth) + " levels");
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

namespace {

char lower(char c) {
  return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c;
}

std::string lowered(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(), lower);
  return out;
}

std::string_view trimmed(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) {
    text.remove_prefix(1);
  }
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) {
    text.remove_suffix(1);
  }
  return text;
}

/// At most 100 bytes of an already validated value, for an error message.
std::string quote_value(std::string_view text) {
  std::string out(text.substr(0, 100));
  while (!out.empty() && !valid_utf8(out)) {
    out.pop_back();  // do not cut a character in two
  }
  return "\"" + out + (text.size() > 100 ? "...\"" : "\"");
}

/// A dotted quad 127.a.b.c.
bool loopback_literal(std::string_view name) {
  if (name == "[::1]") {
    return true;
  }
  int parts = 0;
  std::size_t i = 0;
  while (i <= name.size()) {
    const std::size_t dot = std::min(name.find('.', i), name.size());
    const std::string_view part = name.substr(i, dot - i);
    if (part.empty() || part.size() > 3 ||
        part.find_first_not_of("0123456789") != std::string_view::npos ||
        std::atoi(std::string(part).c_str()) > 255) {
      return false;
    }
    if (parts == 0 && part != "127") {
      return false;
    }
    ++parts;
    i = dot + 1;
  }
  return parts == 4;
}

}  // namespace

std::string host_name(std::string_view header) {
  header = trimmed(header);
  std::string_view name;
  std::string_view port;
  if (!header.empty() && header.front() == '[') {
    const std::size_t close = header.find(']');
    if (close == std::string_view::npos) {
      return {};
    }
    name = header.substr(0, close + 1);
    const std::string_view after = header.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':') {
        return {};
      }
      port = after.substr(1);
    }
  } else {
    const std::size_t colon = header.find(':');
    name = header.substr(0, colon);
    if (colon != std::string_view::npos) {
      port = header.substr(colon + 1);
    }
    if (name.find_first_of("[]/@\\ ") != std::string_view::npos) {
      return {};
    }
  }
  if (port.find_first_not_of("0123456789") != std::string_view::npos || port.size() > 5) {
    return {};
  }
  return lowered(name);
}

std::string allowed_cors_origin(std::string_view origin, const AccessPolicy& policy) {
  const std::string o = lowered(trimmed(origin));
  for (const std::string& allowed : policy.origins) {
    if (!o.empty() && lowered(allowed) == o) {
      return o;
    }
  }
  return {};
}

void check_request(const RequestHead& r, const AccessPolicy& policy) {
  for (const std::string_view part : {r.method, r.path, r.query}) {
    if (!valid_utf8(part)) {
      throw RequestError(400, "the request line is not valid UTF-8 (after %-decoding)");
    }
  }
  for (const std::string_view header :
       {r.host, r.origin, r.sec_fetch_site, r.content_type, r.authorization}) {
    if (!valid_utf8(header)) {
      throw RequestError(400,
                         "a header (Host, Origin, Sec-Fetch-Site, Content-Type or "
                         "Authorization) is not valid UTF-8");
    }
  }
  // Host first: a page on a rebound name reaches nothing, not even the status.
  const std::string host = host_name(r.host);
  if (host.empty()) {
    throw RequestError(400, "a request needs a Host header of the form NAME[:PORT]");
  }
  const bool host_known =
      host == "localhost" || loopback_literal(host) ||
      std::find(policy.hosts.begin(), policy.hosts.end(), host) != policy.hosts.end();
  if (!host_known) {
    throw RequestError(421, "Host " + quote_value(host) +
                                " is not a name of this server (serve --allow-host NAME to "
                                "accept it)");
  }
  // Origin: the server's own (the scheme and the Host the browser sent) or one allowed.
  const std::string origin = lowered(trimmed(r.origin));
  const bool origin_allowed = !allowed_cors_origin(origin, policy).empty();
  if (!origin.empty() && !origin_allowed) {
    const std::string own = (policy.tls ? "https://" : "http://") + lowered(trimmed(r.host));
    if (origin != own) {
      throw RequestError(403, "Origin " + quote_value(origin) +
                                  " may not use this server (serve --allow-origin URL to allow "
                                  "it)");
    }
  }
  if (lowered(trimmed(r.sec_fetch_site)) == "cross-site" && !origin_allowed) {
    throw RequestError(403, "a cross-site request" +
                                (origin.empty() ? std::string() : " from " + quote_value(origin)) +
                                " may not use this server (serve --allow-origin URL to allow it)");
  }
  // A state change must say it is JSON: a browser preflights that, and no other form or
  // "simple" request gets through.
  const bool reads = r.method == "GET" || r.method == "HEAD";
  if (!reads && r.method != "OPTIONS") {
    const std::string_view type = trimmed(r.content_type.substr(0, r.content_type.find(';')));
    if (lowered(type) != "application/json") {
      throw RequestError(415, r.content_type.empty()
                                  ? std::string("a ") + std::string(r.method) +
                                        " needs \"Content-Type: application/json\""
                                  : "Content-Type " + quote_value(r.content_type) +
                                        " refused: send \"Content-Type: application/json\"");
    }
  }
  const std::string query_token = reads ? query_value(r.query, "token") : std::string();
  const Access access =
      check_access(r.peer, r.authorization, query_token, policy.token, policy.auth);
  if (access == Access::missing_token) {
    throw RequestError(401, policy.auth == AuthMode::always
                                ? "this server asks every client for \"Authorization: Bearer "
                                  "<token>\" (serve --auth always; the token file of the serve "
                                  "host)"
                                : "a non-local client needs \"Authorization: Bearer <token>\" "
                                  "(the token file of the serve host)");
  }
  if (access == Access::wrong_token) {
    throw RequestError(401, "wrong token");
  }
}

}  // namespace kr210::server
