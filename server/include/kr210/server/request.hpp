#pragma once
/// The request side of the control plane, sans I/O: the route table, the JSON body parsers and
/// the access rule. Pure functions over strings, so the fuzzer (tools/fuzz) and the unit tests
/// drive them without a socket. Every parser throws RequestError (an HTTP status and a message
/// naming the key, the value found and what is allowed); nothing here touches the controller.
/// Allocates; never on the control thread.

#include "kr210/kinematics/model.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace kr210::server {

using Json = nlohmann::json;

/// A request the server answers with `status` (4xx) and {"error": what()}.
class RequestError : public std::runtime_error {
 public:
  RequestError(int status, const std::string& message)
      : std::runtime_error(message), status_(status) {}
  [[nodiscard]] int status() const noexcept { return status_; }

 private:
  int status_;
};

/// One resource of API v1 ("{id}" stands for a path segment). docs/api/openapi.yaml lists
/// exactly these (tests/server checks it).
struct Route {
  const char* method;
  const char* path;
  const char* summary;
};
[[nodiscard]] const std::vector<Route>& routes();

/// The route `method path` names, or nullptr. `id` receives the {id} segment if any.
/// Throws RequestError 405 when the path exists with other methods only.
[[nodiscard]] const Route* match_route(std::string_view method, std::string_view path,
                                       std::string& id);

/// The body as a JSON object: 413 above `max_bytes`, 400 when it is not UTF-8, nests deeper than
/// kMaxNesting, is not JSON or not an object (an empty body is the empty object).
[[nodiscard]] Json parse_body(std::string_view body, std::size_t max_bytes);

struct MoveRequest {
  enum class Type { ptp_joints, ptp_pose, lin_pose };
  Type type = Type::ptp_joints;
  kinematics::JointVector joints = kinematics::JointVector::Zero();  ///< [rad]
  Eigen::Vector3d xyz_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  double speed_pct = 50.0;  ///< 1..100
};
/// {"type":"ptp","joints":[6]} | {"type":"ptp"|"lin","pose":{"xyz":[3],"rpy":[3]}}, "speed":P.
/// Joint limits are checked here too (400 naming the joint, its value and its limits).
[[nodiscard]] MoveRequest parse_move(const Json& body, const kinematics::JointLimits& limits);

struct JogRequest {
  enum class Mode { joint, cartesian, stop };
  Mode mode = Mode::stop;
  int axis = 0;                                          ///< joint mode: 0..5
  double speed_pct = 0.0;                                ///< joint mode: -100..100 of the jog limit
  bool tool_frame = false;                               ///< cartesian: base (false) or tool frame
  Eigen::Vector3d linear_pct = Eigen::Vector3d::Zero();  ///< cartesian: -100..100 each
  Eigen::Vector3d angular_pct = Eigen::Vector3d::Zero();  ///< cartesian: -100..100 each
};
[[nodiscard]] JogRequest parse_jog(const Json& body);

/// {"action":"open"|"close"}: true for close.
[[nodiscard]] bool parse_gripper(const Json& body);

struct PickPlaceRequest {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  ///< the cylinder centre (base_link)
  double speed_pct = 100.0;
};
/// {"target":[x,y,z]} (finite, within 5 m of the base), optional "speed".
[[nodiscard]] PickPlaceRequest parse_pick_place(const Json& body);

/// The stream rate from a query string ("rate=HZ"): default 50, clamped to [1, max_hz];
/// 400 on a value that is not a positive number.
[[nodiscard]] double parse_stream_rate(std::string_view query, double max_hz);
/// The value of `key` in a query string ("a=1&token=x"), empty if absent (no %-decoding).
[[nodiscard]] std::string query_value(std::string_view query, std::string_view key);

/// True for 127.0.0.0/8, ::1 and ::ffff:127.x.y.z (civetweb's remote_addr text).
[[nodiscard]] bool is_loopback(std::string_view address);

/// True when `text` is well-formed UTF-8 (no overlong forms, no surrogates, nothing above
/// U+10FFFF): only such text may go into a JSON answer.
[[nodiscard]] bool valid_utf8(std::string_view text) noexcept;

/// The deepest nesting of arrays and objects a body may have (a cheap scan before any parser).
constexpr int kMaxNesting = 64;
/// 400 when `body` nests arrays and objects deeper than `max_depth` (brackets inside JSON
/// strings do not count). Runs before the parser, so no depth reaches its recursion.
void check_nesting(std::string_view body, int max_depth = kMaxNesting);

/// Who needs the bearer token: `local`, only peers that are not loopback; `always`, every peer.
enum class AuthMode { local, always };

enum class Access { granted, missing_token, wrong_token };
/// The token rule: under AuthMode::local loopback peers need no token; any other peer (every
/// peer under AuthMode::always) needs "Bearer <token>" in the Authorization header (or
/// `query_token`, which the caller passes only where a browser cannot send a header). Compared in
/// constant time; an empty `token` lets no one in who needs one.
[[nodiscard]] Access check_access(std::string_view peer, std::string_view authorization,
                                  std::string_view query_token, std::string_view token,
                                  AuthMode mode = AuthMode::local);

/// What the gate lets in (docs/control-plane.md "Access").
struct AccessPolicy {
  AuthMode auth = AuthMode::local;
  std::string token;  ///< empty: none set up (then only loopback peers under `local` get in)
  /// Host names accepted besides localhost and the loopback literals: the listen addresses,
  /// the host's own addresses for a wildcard listener, `--allow-host` names. Lower case, no port.
  std::vector<std::string> hosts;
  /// Origins of other pages that may drive the API (`--allow-origin`), "scheme://host[:port]".
  std::vector<std::string> origins;
  bool tls = false;  ///< the server's own origin is https://HOST (else http://HOST)
};

/// The parts of a request the gate judges; an absent header is empty.
struct RequestHead {
  std::string_view method;
  std::string_view path;  ///< %-decoded
  std::string_view query;
  std::string_view peer;  ///< the remote address
  std::string_view host;
  std::string_view origin;
  std::string_view sec_fetch_site;
  std::string_view content_type;
  std::string_view authorization;
};

/// The gate every request passes before any handler (the WebSocket handshake too). Throws
/// RequestError: 400 for a path, query or header that is not UTF-8 and for a missing or
/// malformed Host; 421 for a Host not allowed (DNS rebinding); 403 naming the Origin when it is
/// neither the server's own nor allowed, and for "Sec-Fetch-Site: cross-site" from an origin not
/// allowed; 415 for a method other than GET, HEAD and OPTIONS without "Content-Type:
/// application/json"; 401 without the token where it is needed (?token= only on GET and HEAD).
void check_request(const RequestHead& request, const AccessPolicy& policy);

/// `origin` when it is one of policy.origins (for Access-Control-Allow-Origin), else empty.
[[nodiscard]] std::string allowed_cors_origin(std::string_view origin, const AccessPolicy& policy);

/// The host part of a Host header ("[::1]:8210" -> "[::1]", "Example:80" -> "example"), lower
/// case; empty when the header is empty or malformed.
[[nodiscard]] std::string host_name(std::string_view host_header);

}  // namespace kr210::server
