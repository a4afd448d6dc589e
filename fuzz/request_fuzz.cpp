// libFuzzer target: the control plane's request parsers (server/src/request.cpp), the code every
// HTTP request of `kr210ctl serve` goes through before anything reaches the controller.
//
// Input layout: [selector, rest...]. selector % 7 picks what `rest` is fed to:
//   0 a body for POST /api/v1/move     1 a body for /api/v1/jog      2 a body for /api/v1/gripper
//   3 a body for /api/v1/pick-place    4 "METHOD PATH" for the router 5 a query string (stream
//     rate, token) and an Authorization header for the access rule, split at the first '\n'
//   6 a request head for the gate (check_request): method, path, query, peer, Host, Origin,
//     Sec-Fetch-Site, Content-Type, Authorization, one per line (bodies 0-3 cover nesting)
// The only failure a parser may report is RequestError with a 4xx status and a message that is
// valid UTF-8 (it goes into a JSON answer); any other exception, a crash or a sanitizer report is
// a bug. Parsed values must be finite and within their ranges; what the gate lets through has an
// allowed Host, a JSON content type on a state change and the token where one is needed.
#include "kr210/server/request.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

using namespace kr210::server;

namespace {

void check(bool ok) {
  if (!ok) {
    __builtin_trap();
  }
}

kr210::kinematics::JointLimits limits() {
  kr210::kinematics::JointLimits l;
  l.lower_rad.setConstant(-3.0);
  l.upper_rad.setConstant(3.0);
  return l;
}

void run(std::uint8_t selector, std::string_view rest) {
  constexpr std::size_t kMaxBody = 4096;
  switch (selector % 7) {
    case 0: {
      const MoveRequest m = parse_move(parse_body(rest, kMaxBody), limits());
      check(m.speed_pct >= 1.0 && m.speed_pct <= 100.0);
      check(m.joints.allFinite() && m.xyz_m.allFinite() && m.rpy_rad.allFinite());
      if (m.type == MoveRequest::Type::ptp_joints) {
        check((m.joints.array().abs() <= 3.0).all());
      }
      break;
    }
    case 1: {
      const JogRequest j = parse_jog(parse_body(rest, kMaxBody));
      check(j.axis >= 0 && j.axis <= 5);
      check(std::abs(j.speed_pct) <= 100.0);
      check((j.linear_pct.array().abs() <= 100.0).all());
      check((j.angular_pct.array().abs() <= 100.0).all());
      break;
    }
    case 2:
      (void)parse_gripper(parse_body(rest, kMaxBody));
      break;
    case 3: {
      const PickPlaceRequest p = parse_pick_place(parse_body(rest, kMaxBody));
      check(p.target_m.allFinite() && (p.target_m.array().abs() <= 5.0).all());
      break;
    }
    case 4: {
      const std::size_t space = rest.find(' ');
      std::string id;
      const Route* r = match_route(
          rest.substr(0, space), space == std::string_view::npos ? "" : rest.substr(space + 1), id);
      check(r == nullptr || std::string_view(r->path).substr(0, 8) == "/api/v1/");
      break;
    }
    case 6: {
      std::string_view field[9];
      std::size_t from = 0;
      for (std::string_view& f : field) {
        const std::size_t nl = std::min(rest.find('\n', from), rest.size());
        f = from <= rest.size() ? rest.substr(from, nl - from) : std::string_view();
        from = nl + 1;
      }
      RequestHead head;
      head.method = field[0];
      head.path = field[1];
      head.query = field[2];
      head.peer = field[3];
      head.host = field[4];
      head.origin = field[5];
      head.sec_fetch_site = field[6];
      head.content_type = field[7];
      head.authorization = field[8];
      AccessPolicy policy;
      policy.token = "0123456789abcdef0123456789abcdef";
      policy.hosts = {"robot.cell"};
      policy.origins = {"http://127.0.0.1:9"};
      policy.auth = (selector & 0x80) != 0 ? AuthMode::always : AuthMode::local;
      check_request(head, policy);  // passed: what let it through must hold
      check(!host_name(head.host).empty());
      const bool reads = head.method == "GET" || head.method == "HEAD";
      std::string type(head.content_type.substr(0, head.content_type.find(';')));
      std::erase_if(type, [](char c) { return c == ' ' || c == '\t'; });
      std::transform(type.begin(), type.end(), type.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      check(reads || head.method == "OPTIONS" || type == "application/json");
      if (policy.auth == AuthMode::always || !is_loopback(head.peer)) {
        check(head.authorization == "Bearer " + policy.token ||
              (reads && query_value(head.query, "token") == policy.token));
      }
      break;
    }
    default: {
      const std::size_t nl = rest.find('\n');
      const std::string_view query = rest.substr(0, nl);
      const std::string_view header = nl == std::string_view::npos ? "" : rest.substr(nl + 1);
      const double hz = parse_stream_rate(query, 1000.0);
      check(hz >= 1.0 && hz <= 1000.0);
      const std::string token = query_value(query, "token");
      // A non-local peer gets in with exactly the token, never with anything else.
      const std::string secret = "0123456789abcdef0123456789abcdef";
      const Access a = check_access("192.0.2.7", header, token, secret);
      check(a != Access::granted || header == "Bearer " + secret ||
            (header.substr(0, 7) != "Bearer " && token == secret));
      check(check_access("127.0.0.1", header, token, secret) == Access::granted);
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) {
    return 0;
  }
  const std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    run(data[0], rest);
  } catch (const RequestError& e) {
    check(e.status() >= 400 && e.status() < 500);
    check(valid_utf8(e.what()));
  }
  return 0;
}
