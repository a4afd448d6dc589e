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

/// The body as a JSON object: 413 above `max_bytes`, 400 when it is not JSON or not an object
/// (an empty body is the empty object).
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

enum class Access { granted, missing_token, wrong_token };
/// The access rule: loopback peers need no token; any other peer needs "Bearer <token>" in the
/// Authorization header (or, for a WebSocket upgrade from a browser, `query_token`). Compared in
/// constant time.
[[nodiscard]] Access check_access(std::string_view peer, std::string_view authorization,
                                  std::string_view query_token, std::string_view token);

}  // namespace kr210::server
