// The request side of the control plane without a socket: parsers, routes, the access rule.
#include "kr210/server/request.hpp"
#include "kr210/config/robot.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace kr210::server {
namespace {

int status_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const RequestError& e) {
    return e.status();
  }
  return 0;
}

const kinematics::JointLimits& limits() {
  static const config::RobotConfig robot = config::load_robot(config::default_robot_path());
  return robot.model.limits;
}

TEST(ServerRequest, BodyLimitsAndSyntax) {
  EXPECT_EQ(parse_body("", 100), Json::object());
  EXPECT_EQ(parse_body(" {\"a\":1} ", 100)["a"], 1);
  EXPECT_EQ(status_of([] { (void)parse_body(std::string(101, ' '), 100); }), 413);
  EXPECT_EQ(status_of([] { (void)parse_body("{\"a\":", 100); }), 400);
  EXPECT_EQ(status_of([] { (void)parse_body("[1,2]", 100); }), 400);
  EXPECT_EQ(status_of([] { (void)parse_body("\xff\xfe", 100); }), 400);
  try {
    (void)parse_body(std::string(101, ' '), 100);
  } catch (const RequestError& e) {
    EXPECT_NE(std::string(e.what()).find("limit of 100"), std::string::npos) << e.what();
  }
}

TEST(ServerRequest, MoveParsesTheThreeFormsAndRefusesBadOnes) {
  MoveRequest m =
      parse_move(Json::parse(R"({"type":"ptp","joints":[0.1,0,0,0,0.2,0],"speed":30})"), limits());
  EXPECT_EQ(m.type, MoveRequest::Type::ptp_joints);
  EXPECT_DOUBLE_EQ(m.joints[4], 0.2);
  EXPECT_DOUBLE_EQ(m.speed_pct, 30.0);
  m = parse_move(Json::parse(R"({"type":"lin","pose":{"xyz":[2,0,1.5],"rpy":[0,1.5,0]}})"),
                 limits());
  EXPECT_EQ(m.type, MoveRequest::Type::lin_pose);
  EXPECT_DOUBLE_EQ(m.xyz_m.x(), 2.0);
  EXPECT_DOUBLE_EQ(m.speed_pct, 50.0);  // default
  m = parse_move(Json::parse(R"({"type":"ptp","pose":{"xyz":[2,0,1.5],"rpy":[0,0,0]}})"), limits());
  EXPECT_EQ(m.type, MoveRequest::Type::ptp_pose);

  for (const char* bad : {
           R"({})",
           R"({"type":"circ","joints":[0,0,0,0,0,0]})",
           R"({"type":"ptp"})",
           R"({"type":"ptp","joints":[0,0,0,0,0]})",
           R"({"type":"ptp","joints":[0,0,0,0,0,"x"]})",
           R"({"type":"ptp","joints":[0,0,0,0,0,0],"speed":0})",
           R"({"type":"ptp","joints":[0,0,0,0,0,0],"speed":101})",
           R"({"type":"ptp","joints":[0,0,0,0,0,0],"speed":"fast"})",
           R"({"type":"ptp","joints":[9,0,0,0,0,0]})",
           R"({"type":"lin","joints":[0,0,0,0,0,0]})",
           R"({"type":"lin","pose":{"xyz":[2,0,1.5]}})",
           R"({"type":"lin","pose":[1,2,3]})",
           R"({"type":"ptp","joints":[0,0,0,0,0,0],"pose":{"xyz":[2,0,1.5],"rpy":[0,0,0]}})",
           R"({"type":1})",
       }) {
    EXPECT_EQ(status_of([&] { (void)parse_move(Json::parse(bad), limits()); }), 400) << bad;
  }
  // A joint outside its limits names the joint and its limits.
  try {
    (void)parse_move(Json::parse(R"({"type":"ptp","joints":[0,3,0,0,0,0]})"), limits());
    FAIL() << "joint 2 at 3 rad accepted";
  } catch (const RequestError& e) {
    EXPECT_NE(std::string(e.what()).find("joint 2's limits"), std::string::npos) << e.what();
  }
}

TEST(ServerRequest, JogModesAndBounds) {
  JogRequest j = parse_jog(Json::parse(R"({"mode":"joint","axis":3,"speed":-40})"));
  EXPECT_EQ(j.mode, JogRequest::Mode::joint);
  EXPECT_EQ(j.axis, 3);
  EXPECT_DOUBLE_EQ(j.speed_pct, -40.0);
  j = parse_jog(Json::parse(R"({"mode":"cartesian","frame":"tool","linear":[10,0,0]})"));
  EXPECT_EQ(j.mode, JogRequest::Mode::cartesian);
  EXPECT_TRUE(j.tool_frame);
  EXPECT_DOUBLE_EQ(j.linear_pct.x(), 10.0);
  EXPECT_TRUE(j.angular_pct.isZero());
  EXPECT_EQ(parse_jog(Json::parse(R"({"mode":"stop"})")).mode, JogRequest::Mode::stop);
  for (const char* bad :
       {R"({"mode":"joint","axis":6,"speed":10})", R"({"mode":"joint","axis":1.5,"speed":10})",
        R"({"mode":"joint","axis":1,"speed":101})", R"({"mode":"joint","axis":1})",
        R"({"mode":"cartesian","frame":"world","linear":[1,0,0]})",
        R"({"mode":"cartesian","linear":[200,0,0]})", R"({"mode":"fly"})", R"({})"}) {
    EXPECT_EQ(status_of([&] { (void)parse_jog(Json::parse(bad)); }), 400) << bad;
  }
}

TEST(ServerRequest, GripperPickPlaceAndStreamRate) {
  EXPECT_TRUE(parse_gripper(Json::parse(R"({"action":"close"})")));
  EXPECT_FALSE(parse_gripper(Json::parse(R"({"action":"open"})")));
  EXPECT_EQ(status_of([] { (void)parse_gripper(Json::parse(R"({"action":"squeeze"})")); }), 400);
  const PickPlaceRequest p = parse_pick_place(Json::parse(R"({"target":[2.6,0.9,0.911]})"));
  EXPECT_DOUBLE_EQ(p.target_m.z(), 0.911);
  EXPECT_EQ(status_of([] { (void)parse_pick_place(Json::parse(R"({"target":[2.6,0.9]})")); }), 400);
  EXPECT_EQ(status_of([] { (void)parse_pick_place(Json::parse(R"({"target":[1e9,0,0]})")); }), 400);
  EXPECT_DOUBLE_EQ(parse_stream_rate("", 1000), 50.0);
  EXPECT_DOUBLE_EQ(parse_stream_rate("rate=250", 1000), 250.0);
  EXPECT_DOUBLE_EQ(parse_stream_rate("token=x&rate=5000", 1000), 1000.0);  // up to the loop rate
  EXPECT_EQ(status_of([] { (void)parse_stream_rate("rate=fast", 1000); }), 400);
  EXPECT_EQ(status_of([] { (void)parse_stream_rate("rate=-1", 1000); }), 400);
  EXPECT_EQ(query_value("a=1&token=abc&b", "token"), "abc");
  EXPECT_EQ(query_value("a=1&b", "token"), "");
}

TEST(ServerRequest, RoutesMatchWith404And405) {
  std::string id;
  ASSERT_NE(match_route("GET", "/api/v1/status", id), nullptr);
  ASSERT_NE(match_route("GET", "/api/v1/jobs/17", id), nullptr);
  EXPECT_EQ(id, "17");
  EXPECT_EQ(match_route("GET", "/api/v1/nothing", id), nullptr);
  EXPECT_EQ(match_route("GET", "/api/v1/jobs/1/2", id), nullptr);
  EXPECT_EQ(status_of([&] { (void)match_route("DELETE", "/api/v1/status", id); }), 405);
  EXPECT_EQ(status_of([&] { (void)match_route("GET", "/api/v1/move", id); }), 405);
  // Found by the fuzzer: a 405 named the raw method and path, so an invalid UTF-8 byte in them
  // made a message no JSON writer could carry. The message shows such bytes as '?'.
  try {
    (void)match_route("GETl",
                      "/api/v1/jobs/\x97"
                      "2",
                      id);
    ADD_FAILURE() << "a method no route has is 405";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.status(), 405);
    EXPECT_TRUE(valid_utf8(e.what())) << e.what();
    EXPECT_NE(std::string(e.what()).find("/api/v1/jobs/?2"), std::string::npos) << e.what();
  }
  // The same for a stream rate that is not a number (also found by the fuzzer).
  try {
    (void)parse_stream_rate(
        "rate=250\xa8"
        "4",
        1000.0);
    ADD_FAILURE() << "rate=250<byte>4 is not a number";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.status(), 400);
    EXPECT_TRUE(valid_utf8(e.what())) << e.what();
  }
}

TEST(ServerRequest, AccessNeedsTheTokenFromNonLocalPeersOnly) {
  const std::string token = "0123456789abcdef0123456789abcdef";
  EXPECT_EQ(check_access("127.0.0.1", "", "", token), Access::granted);
  EXPECT_EQ(check_access("127.3.2.1", "", "", ""), Access::granted);
  EXPECT_EQ(check_access("::1", "", "", token), Access::granted);
  EXPECT_EQ(check_access("::ffff:127.0.0.1", "", "", token), Access::granted);
  EXPECT_EQ(check_access("192.0.2.7", "", "", token), Access::missing_token);
  EXPECT_EQ(check_access("::ffff:10.0.0.1", "", "", token), Access::missing_token);
  EXPECT_EQ(check_access("192.0.2.7", "Bearer " + token, "", token), Access::granted);
  EXPECT_EQ(check_access("192.0.2.7", "", token, token), Access::granted);
  EXPECT_EQ(check_access("192.0.2.7", "Bearer " + token + "x", "", token), Access::wrong_token);
  EXPECT_EQ(check_access("192.0.2.7", "Bearer " + token.substr(1), "", token), Access::wrong_token);
  EXPECT_EQ(check_access("192.0.2.7", "Basic abc", "", token), Access::missing_token);
  EXPECT_EQ(check_access("192.0.2.7", "Bearer ", "", ""), Access::wrong_token);
  EXPECT_EQ(check_access("1270.0.0.1", "", "", token), Access::missing_token);
}

}  // namespace
}  // namespace kr210::server

namespace kr210::server {
namespace {

TEST(ServerRequest, Utf8AndNesting) {
  EXPECT_TRUE(valid_utf8(""));
  EXPECT_TRUE(valid_utf8("plain ascii"));
  EXPECT_TRUE(valid_utf8("\xc3\xa4\xe2\x82\xac\xf0\x9f\x98\x80"));  // ä € 😀
  for (const char* bad : {"\xff", "\xc3\x28", "\xc3", "\xe2\x82", "\xc0\xaf", "\xed\xa0\x80",
                          "\xf4\x90\x80\x80", "\xf8\x88\x80\x80\x80", "a\x80"}) {
    EXPECT_FALSE(valid_utf8(bad)) << bad;
  }
  EXPECT_EQ(status_of([] { check_nesting(std::string(64, '[') + std::string(64, ']')); }), 0);
  EXPECT_EQ(status_of([] { check_nesting(std::string(65, '[') + std::string(65, ']')); }), 400);
  EXPECT_EQ(status_of([] { check_nesting(std::string(100000, '[')); }), 400);
  // Brackets inside strings (escaped quotes included) do not count.
  EXPECT_EQ(status_of([] { check_nesting("{\"a\":\"" + std::string(1000, '[') + "\\\"\"}"); }), 0);
  EXPECT_EQ(
      status_of([] { (void)parse_body(std::string(5000, '[') + std::string(5000, ']'), 1 << 20); }),
      400);
}

RequestHead head(std::string_view method, std::string_view host) {
  RequestHead r;
  r.method = method;
  r.path = "/api/v1/enable";
  r.peer = "127.0.0.1";
  r.host = host;
  r.content_type = method == "GET" ? "" : "application/json";
  return r;
}

TEST(ServerRequest, GateRefusesForeignHostsOriginsAndContentTypes) {
  AccessPolicy policy;
  policy.hosts = {"robot.cell", "[fe80::1]"};
  policy.origins = {"http://127.0.0.1:9"};
  const auto status = [&policy](const RequestHead& r) {
    return status_of([&] { check_request(r, policy); });
  };
  for (const char* host : {"127.0.0.1", "127.0.0.1:8210", "localhost:1", "[::1]:8210", "[::1]",
                           "127.3.2.1", "ROBOT.cell:80", "[fe80::1]:8210"}) {
    EXPECT_EQ(status(head("POST", host)), 0) << host;
  }
  for (const char* host : {"evil.example", "evil.example:8210", "127.0.0.1.evil", "robot.cell.",
                           "128.0.0.1", "[::2]", "127.0.0.256"}) {
    EXPECT_EQ(status(head("GET", host)), 421) << host;
  }
  for (const char* host : {"", " ", "a:b", "[::1", "x/y", "u@h"}) {
    EXPECT_EQ(status(head("GET", host)), 400) << host;
  }
  RequestHead r = head("POST", "127.0.0.1:8210");
  r.origin = "http://127.0.0.1:8210";
  EXPECT_EQ(status(r), 0);  // the pendant: same origin
  r.origin = "http://127.0.0.1:9";
  EXPECT_EQ(status(r), 0);  // --allow-origin
  r.sec_fetch_site = "cross-site";
  EXPECT_EQ(status(r), 0);
  r.origin = "http://evil.example";
  EXPECT_EQ(status(r), 403);
  try {
    check_request(r, policy);
  } catch (const RequestError& e) {
    EXPECT_NE(std::string(e.what()).find("http://evil.example"), std::string::npos) << e.what();
  }
  r.origin = "";
  EXPECT_EQ(status(r), 403);  // Sec-Fetch-Site: cross-site alone
  r.sec_fetch_site = "same-origin";
  for (const char* type : {"text/plain;charset=UTF-8", "application/x-www-form-urlencoded",
                           "multipart/form-data; boundary=x", "", "application/jsonx"}) {
    r.content_type = type;
    EXPECT_EQ(status(r), 415) << type;
  }
  for (const char* type : {"application/json", "Application/JSON; charset=utf-8"}) {
    r.content_type = type;
    EXPECT_EQ(status(r), 0) << type;
  }
  r.content_type = "";
  r.method = "GET";
  EXPECT_EQ(status(r), 0);
  r.path = "/api/\xff";
  EXPECT_EQ(status(r), 400);
}

TEST(ServerRequest, GateAsksForTheTokenWhereTheModeSays) {
  AccessPolicy policy;
  policy.token = "0123456789abcdef";
  RequestHead r = head("POST", "127.0.0.1");
  const auto status = [&policy](const RequestHead& h) {
    return status_of([&] { check_request(h, policy); });
  };
  EXPECT_EQ(status(r), 0);  // local: loopback needs none
  r.peer = "192.0.2.7";
  EXPECT_EQ(status(r), 401);
  r.query = "token=0123456789abcdef";
  EXPECT_EQ(status(r), 401);  // never on a state change
  r.method = "GET";
  EXPECT_EQ(status(r), 0);  // the page's GET and the WebSocket handshake
  policy.auth = AuthMode::always;
  r.peer = "127.0.0.1";
  r.query = "";
  EXPECT_EQ(status(r), 401);  // always: loopback too
  r.authorization = "Bearer 0123456789abcdef";
  EXPECT_EQ(status(r), 0);
  r.authorization = "Bearer 0123456789abcdeX";
  EXPECT_EQ(status(r), 401);
  policy.token.clear();
  r.authorization = "Bearer ";
  EXPECT_EQ(status(r), 401);  // nothing configured: nothing gets in that needs a token
}

}  // namespace
}  // namespace kr210::server
