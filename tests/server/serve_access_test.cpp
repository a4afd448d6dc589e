// `kr210ctl serve` tried as an attacker would (issue "the control plane hardened"): requests a
// web page on another origin can send (a "simple" cross-site POST, a rebound Host, a WebSocket
// from a foreign Origin), with and without a token configured, are refused and change nothing;
// byte sequences that ended the process before (invalid UTF-8 paths, deep nesting, a symbolic
// link out of the page folder, an empty Host, a flood of jobs, an oversized WebSocket frame) get
// a 4xx of the server's own words and the process lives; a WebSocket client that stops reading
// stalls no one and is dropped. Only 127.0.0.1.
#include "kr210/server/request.hpp"
#include "serve_process.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace kr210::server::test::access {
namespace {

const std::vector<std::string> kSim = {"--backend", "sim", "--rate", "250"};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

/// A request as bytes: METHOD PATH, the Host, extra header lines, the body (Content-Length set).
std::string request(const std::string& method, const std::string& path, const std::string& host,
                    const std::string& headers, const std::string& body = "") {
  std::string r = method + " " + path + " HTTP/1.1\r\n";
  if (!host.empty()) {
    r += "Host: " + host + "\r\n";
  }
  r += "Connection: close\r\n" + headers;
  if (!body.empty() || method == "POST") {
    r += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  }
  return r + "\r\n" + body;
}

/// A 4xx whose body is a JSON object {"error": TEXT} (so: valid UTF-8, the server's own words).
::testing::AssertionResult refused_with_json(const Response& r, int status = 0) {
  const bool code_ok = status != 0 ? r.status == status : (r.status >= 400 && r.status < 500);
  const Json body = r.json();
  if (!code_ok || !body.is_object() || !body.contains("error") || !body["error"].is_string()) {
    return ::testing::AssertionFailure() << "got " << r.status << " " << r.head << "\n" << r.body;
  }
  const std::string error = body["error"].get<std::string>();
  if (error.find("json.exception") != std::string::npos ||
      error.find("[json") != std::string::npos) {
    return ::testing::AssertionFailure() << "a library's text: " << error;
  }
  return ::testing::AssertionSuccess();
}

std::string token_of(const std::string& file) {
  std::string token = slurp(file);
  token.erase(token.find_last_not_of("\r\n") + 1);
  return token;
}

/// The state the refused requests must leave alone: not enabled, no job.
void expect_unchanged(const Serve& serve, const std::string& auth) {
  const Response status = serve.get("/api/v1/status", "127.0.0.1", auth);
  ASSERT_EQ(status.status, 200) << status.body;
  EXPECT_FALSE(status.json().at("enabled").get<bool>());
  const Response jobs = serve.get("/api/v1/jobs", "127.0.0.1", auth);
  ASSERT_EQ(jobs.status, 200) << jobs.body;
  EXPECT_TRUE(jobs.json().at("jobs").empty()) << jobs.body;
}

void cross_site_refused(bool with_token) {
  const std::string dir = temp_dir(with_token ? "xsite-token" : "xsite");
  const std::string token_file = dir + "/serve.token";
  ::unlink(token_file.c_str());
  Serve serve(with_token ? "xsite-token" : "xsite",
              with_token ? with(kSim, {"--auth", "always", "--token-file", token_file}) : kSim);
  ASSERT_GT(serve.port(), 0) << serve.err();
  const std::string auth =
      with_token ? "Authorization: Bearer " + token_of(token_file) + "\r\n" : std::string();
  const std::string here = "127.0.0.1:" + std::to_string(serve.port());
  const int port = serve.port();
  const auto send = [port](const std::string& bytes) {
    return raw_request("127.0.0.1", port, bytes);
  };
  // What fetch(url, {method: "POST", mode: "no-cors", body: "{}"}) sends from another page.
  for (const char* path : {"/api/v1/enable", "/api/v1/move", "/api/v1/jog", "/api/v1/pick-place"}) {
    const Response r =
        send(request("POST", path, here,
                     "Content-Type: text/plain;charset=UTF-8\r\n"
                     "Origin: http://evil.example\r\nSec-Fetch-Site: cross-site\r\n" +
                         auth,
                     "{}"));
    EXPECT_TRUE(refused_with_json(r, 403)) << path;
    EXPECT_NE(r.body.find("http://evil.example"), std::string::npos) << r.body;
  }
  // The same without an Origin (an older browser): the content type alone refuses it.
  EXPECT_TRUE(refused_with_json(
      send(request("POST", "/api/v1/enable", here, "Content-Type: text/plain\r\n" + auth, "{}")),
      415));
  // A form post.
  EXPECT_TRUE(refused_with_json(
      send(request("POST", "/api/v1/enable", here,
                   "Content-Type: application/x-www-form-urlencoded\r\n" + auth, "a=1")),
      415));
  // A JSON POST from a foreign origin (a preflight would have been refused too).
  EXPECT_TRUE(refused_with_json(
      send(request("POST", "/api/v1/enable", here,
                   "Content-Type: application/json\r\nOrigin: http://127.0.0.1:9\r\n" + auth,
                   "{}")),
      403));
  EXPECT_TRUE(refused_with_json(
      send(request("POST", "/api/v1/enable", here,
                   "Content-Type: application/json\r\nOrigin: null\r\n" + auth, "{}")),
      403));
  EXPECT_TRUE(refused_with_json(
      send(request("POST", "/api/v1/enable", here,
                   "Content-Type: application/json\r\nSec-Fetch-Site: cross-site\r\n" + auth,
                   "{}")),
      403));
  const Response preflight = send(request("OPTIONS", "/api/v1/enable", here,
                                          "Origin: http://evil.example\r\n"
                                          "Access-Control-Request-Method: POST\r\n" +
                                              auth));
  EXPECT_TRUE(refused_with_json(preflight, 403));
  EXPECT_EQ(preflight.head.find("Access-Control-Allow-Origin"), std::string::npos)
      << preflight.head;
  // DNS rebinding: the page's own origin, a Host that is not ours.
  for (const std::string& host : {std::string("evil.example:") + std::to_string(port),
                                  std::string("evil.example"), std::string("127.0.0.1.evil.ex")}) {
    EXPECT_TRUE(refused_with_json(send(request("GET", "/api/v1/status", host, auth)), 421)) << host;
    EXPECT_TRUE(refused_with_json(
        send(request("POST", "/api/v1/enable", host,
                     "Content-Type: application/json\r\nOrigin: http://" + host + "\r\n" + auth,
                     "{}")),
        421))
        << host;
    EXPECT_TRUE(refused_with_json(send(request("GET", "/", host, auth)), 421)) << host;
  }
  // An empty or missing Host.
  EXPECT_TRUE(
      refused_with_json(send(request("GET", "/api/v1/status", "", "Host: \r\n" + auth)), 400));
  EXPECT_TRUE(refused_with_json(send(request("GET", "/api/v1/status", "", auth)), 400));
  // The WebSocket handshake from a foreign Origin (browsers send no preflight for it).
  {
    StreamClient ws(port, "rate=10", "Origin: http://evil.example\r\n" + auth);
    EXPECT_FALSE(ws.upgraded()) << ws.head();
    EXPECT_EQ(ws.head().rfind("HTTP/1.1 403", 0), 0U) << ws.head();
  }
  if (with_token) {
    // Every peer needs the token, loopback included; ?token= only where a browser cannot send
    // a header (GET), never on a state change.
    const std::string token = token_of(token_file);
    EXPECT_TRUE(refused_with_json(serve.get("/api/v1/status"), 401));
    EXPECT_TRUE(refused_with_json(serve.post("/api/v1/enable"), 401));
    EXPECT_TRUE(refused_with_json(serve.post("/api/v1/enable?token=" + token), 401));
    EXPECT_EQ(serve.get("/api/v1/status?token=" + token).status, 200);
    StreamClient ws(port, "rate=10");
    EXPECT_FALSE(ws.upgraded()) << ws.head();
    StreamClient ws_token(port, "rate=10&token=" + token);
    EXPECT_TRUE(ws_token.upgraded()) << ws_token.head();
  }
  expect_unchanged(serve, auth);
  // The server's own origin (the pendant) gets in: the stream, then enable.
  {
    StreamClient ws(port, with_token ? "rate=10&token=" + token_of(token_file) : "rate=10",
                    "Origin: http://" + here + "\r\n");
    EXPECT_TRUE(ws.upgraded()) << ws.head();
  }
  const Response own = send(request("POST", "/api/v1/enable", here,
                                    "Content-Type: application/json\r\nOrigin: http://" + here +
                                        "\r\nSec-Fetch-Site: same-origin\r\n" + auth,
                                    "{}"));
  EXPECT_EQ(own.status, 200) << own.body;
  EXPECT_EQ(own.head.find("Access-Control-Allow-Origin"), std::string::npos) << own.head;
  EXPECT_EQ(send(request("POST", "/api/v1/disable", here,
                         "Content-Type: application/json; charset=utf-8\r\n" + auth, "{}"))
                .status,
            200);
}

TEST(ServeAccessSim, CrossSiteRequestsAreRefusedAndChangeNothing) {
  cross_site_refused(false);
}

TEST(ServeAccessSim, CrossSiteRequestsAreRefusedWithATokenToo) {
  cross_site_refused(true);
}

TEST(ServeAccessSim, AllowedOriginAndHostGetIn) {
  Serve serve("allow", with(kSim, {"--allow-origin", "http://127.0.0.1:9", "--allow-host",
                                   "robot.cell", "--allow-host", "[::1]"}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  const std::string here = "127.0.0.1:" + std::to_string(serve.port());
  // The allowed page's preflight, then its request, both answered for that origin only.
  const Response preflight =
      raw_request("127.0.0.1", serve.port(),
                  request("OPTIONS", "/api/v1/enable", here,
                          "Origin: http://127.0.0.1:9\r\nAccess-Control-Request-Method: POST\r\n"
                          "Access-Control-Request-Headers: content-type\r\n"));
  EXPECT_EQ(preflight.status, 204) << preflight.head;
  EXPECT_NE(preflight.head.find("Access-Control-Allow-Origin: http://127.0.0.1:9"),
            std::string::npos)
      << preflight.head;
  EXPECT_EQ(preflight.head.find("Access-Control-Allow-Origin: *"), std::string::npos);
  const Response status =
      raw_request("127.0.0.1", serve.port(),
                  request("GET", "/api/v1/status", here,
                          "Origin: http://127.0.0.1:9\r\nSec-Fetch-Site: same-site\r\n"));
  EXPECT_EQ(status.status, 200) << status.body;
  const Response named = serve.get("/api/v1/status", "robot.cell");
  EXPECT_EQ(named.status, 200) << named.body;
  EXPECT_EQ(raw_request("127.0.0.1", serve.port(),
                        request("GET", "/api/v1/status", "ROBOT.cell:8210", ""))
                .status,
            200);
  EXPECT_TRUE(refused_with_json(serve.get("/api/v1/status", "robot.cell.evil"), 421));
  // Another origin stays refused.
  EXPECT_TRUE(refused_with_json(
      raw_request(
          "127.0.0.1", serve.port(),
          request("POST", "/api/v1/enable", here,
                  "Content-Type: application/json\r\nOrigin: http://127.0.0.1:10\r\n", "{}")),
      403));
  EXPECT_FALSE(serve.status().at("enabled").get<bool>());
}

TEST(ServeAccessSim, EachListenAddressIsJudgedOnItsOwn) {
  const std::string dir = temp_dir("listen2");
  const std::string token_file = dir + "/serve.token";
  ::unlink(token_file.c_str());
  // The first address is loopback; the second opens the network port, so the token is set up.
  Serve serve("listen2", with(kSim, {"--token-file", token_file}), "127.0.0.1:0,0.0.0.0:0");
  ASSERT_GT(serve.port(), 0) << serve.err();
  struct stat st {};
  ASSERT_EQ(::stat(token_file.c_str(), &st), 0) << "no token set up for 0.0.0.0" << serve.err();
  EXPECT_EQ(st.st_mode & 0777, 0600U);
  EXPECT_EQ(token_of(token_file).size(), 64U);
}

TEST(ServeAccessSim, CrashingInputsGet4xxAndTheProcessLives) {
  const std::string dir = temp_dir("crash");
  const std::string www = dir + "/www";
  ::mkdir(www.c_str(), 0700);
  std::ofstream(www + "/index.html") << "<html>kr210ctl pendant</html>\n";
  std::ofstream(dir + "/secret.txt") << "not for the web\n";
  ::unlink((www + "/leak").c_str());
  ::unlink((www + "/inside").c_str());
  ASSERT_EQ(::symlink((dir + "/secret.txt").c_str(), (www + "/leak").c_str()), 0);
  ASSERT_EQ(::symlink("index.html", (www + "/inside").c_str()), 0);
  Serve serve("crash", with(kSim, {"--www", www, "--max-body", "1048576"}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  const int port = serve.port();
  const std::string here = "127.0.0.1:" + std::to_string(port);
  const auto send = [port](const std::string& bytes) {
    return raw_request("127.0.0.1", port, bytes);
  };
  const std::string json = "Content-Type: application/json\r\n";
  // Invalid UTF-8 in a path, anywhere (these ended the process).
  for (const char* path : {"/api/%ff", "/%ff", "/pendant/%c3%28", "/pendant/x%ff", "/api/v1/%ff",
                           "/api/v1/jobs/%ff", "/api/v1/status?rate=%ff&x=\xff", "/\xff\xfe",
                           "/api/v1/%ed%a0%80", "/pendant/%f8%88%80%80%80"}) {
    EXPECT_TRUE(refused_with_json(send(request("GET", path, here, "")))) << path << serve.err();
    EXPECT_TRUE(refused_with_json(send(request("POST", path, here, json, "{}")))) << path;
  }
  // ... and in headers and the body.
  EXPECT_TRUE(refused_with_json(send(request("GET", "/api/v1/status", "127.0.0.1\xff", ""))));
  EXPECT_TRUE(refused_with_json(
      send(request("GET", "/api/v1/status", here, "Origin: http://\xc3\x28.example\r\n"))));
  EXPECT_TRUE(refused_with_json(
      send(request("POST", "/api/v1/move", here, "Content-Type: application/json\xff\r\n", "{}"))));
  EXPECT_TRUE(refused_with_json(
      send(request("POST", "/api/v1/move", here, json, "{\"type\":\"p\xfftp\"}")), 400));
  // Nesting: 700 to 100,000 levels, arrays and objects.
  for (const std::size_t depth : {65UL, 700UL, 20000UL, 100000UL}) {
    const std::string arrays = std::string(depth, '[') + std::string(depth, ']');
    std::string objects;
    for (std::size_t i = 0; i < depth && objects.size() < 900000; ++i) {
      objects += "{\"a\":";
    }
    objects += "1" + std::string(objects.size() / 5, '}');
    for (const char* path : {"/api/v1/move", "/api/v1/gripper"}) {
      EXPECT_TRUE(refused_with_json(send(request("POST", path, here, json, arrays)), 400))
          << path << " depth " << depth << serve.err();
      EXPECT_TRUE(refused_with_json(send(request("POST", path, here, json, objects)), 400))
          << path << " depth " << depth;
    }
  }
  // 64 levels are still JSON the parsers judge (400 for the wrong shape, not for the depth).
  const Response deep64 = send(
      request("POST", "/api/v1/move", here, json,
              "{\"type\":\"ptp\",\"joints\":" + std::string(63, '[') + std::string(63, ']') + "}"));
  EXPECT_TRUE(refused_with_json(deep64));  // 409 here: not enabled yet
  EXPECT_EQ(deep64.json().value("error", "").find("nests"), std::string::npos) << deep64.body;
  // Static files only from inside the page folder.
  const Response leak = serve.get("/pendant/leak");
  EXPECT_TRUE(refused_with_json(leak, 404)) << leak.body;
  EXPECT_EQ(leak.body.find("not for the web"), std::string::npos);
  EXPECT_EQ(serve.get("/pendant/inside").status, 200);
  EXPECT_EQ(serve.get("/").status, 200);
  EXPECT_TRUE(refused_with_json(send(request("POST", "/pendant/", here, json, "{}")), 405));
  // A flood of jobs: bounded (429 beyond the bound), the queue is cancelled by a stop.
  ASSERT_EQ(serve.post("/api/v1/enable").status, 200) << serve.err();
  int accepted = 0;
  int too_many = 0;
  const Json far = {{"type", "ptp"}, {"joints", {1.0, -0.5, 0.5, 1.0, 0.5, 1.0}}, {"speed", 1}};
  std::map<int, int> answers;
  for (int i = 0; i < 2000; ++i) {
    const Response r = serve.post("/api/v1/move", far);
    accepted += r.status == 202 ? 1 : 0;
    too_many += r.status == 429 ? 1 : 0;
    ++answers[r.status];
    if (r.status == 429 && i == 1999) {
      EXPECT_TRUE(refused_with_json(r, 429));
    }
  }
  std::printf("[measure] 2000 move jobs posted: %d accepted, %d refused with 429\n", accepted,
              too_many);
  for (const auto& [code, n] : answers) {
    std::printf("[measure]   status %d: %d\n", code, n);
  }
  EXPECT_LE(accepted, 64 + 2);
  EXPECT_GE(too_many, 2000 - 64 - 2);
  const Response stop = serve.post("/api/v1/stop");
  EXPECT_EQ(stop.status, 200) << stop.body;
  EXPECT_GE(stop.json().value("cancelled", 0), 60) << stop.body;
  // The process lives and answers.
  EXPECT_TRUE(serve.process().running()) << serve.err();
  const Response alive = serve.get("/api/v1/status");
  EXPECT_EQ(alive.status, 200);
  EXPECT_EQ(alive.json().value("safety", ""), "ok") << alive.body;
  EXPECT_EQ(serve.err().find("terminate called"), std::string::npos) << serve.err();
}

TEST(ServeAccessSim, EveryAnswerClosesItsConnection) {
  // A client that would keep the connection (HTTP/1.1, no "Connection: close") is told the
  // server closes it, for the page and the API alike: it never reuses a connection the server is
  // closing (node's fetch saw "other side closed" when it raced civetweb's keep-alive timeout).
  const std::string dir = temp_dir("close");
  const std::string www = dir + "/www";
  ::mkdir(www.c_str(), 0700);
  std::ofstream(www + "/index.html") << "<html>kr210ctl pendant</html>\n";
  Serve serve("close", with(kSim, {"--www", www}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  const std::string host = "Host: 127.0.0.1:" + std::to_string(serve.port()) + "\r\n";
  for (const char* path : {"/", "/pendant/", "/api/v1/status", "/api/v1/nothing", "/nothing"}) {
    const Response r = raw_request("127.0.0.1", serve.port(),
                                   std::string("GET ") + path + " HTTP/1.1\r\n" + host + "\r\n");
    EXPECT_GT(r.status, 0) << path;
    EXPECT_NE(r.head.find("Connection: close"), std::string::npos) << path << ": " << r.head;
  }
}

TEST(ServeAccessSim, OversizedWebSocketFrameIsClosedWith1009) {
  Serve serve("wsbig", kSim);
  ASSERT_GT(serve.port(), 0) << serve.err();
  StreamClient ws(serve.port(), "rate=5");
  ASSERT_TRUE(ws.upgraded()) << ws.head();
  ASSERT_TRUE(ws.send_frame(0x1, std::string(1 << 20, 'x')));
  const auto end = Clock::now() + 10s;
  while (ws.close_code() == 0 && Clock::now() < end) {
    (void)ws.next(500ms);
  }
  EXPECT_EQ(ws.close_code(), 1009);
  EXPECT_TRUE(serve.process().running());
  EXPECT_EQ(serve.get("/api/v1/status").status, 200);
}

TEST(ServeAccessSim, AClientThatStopsReadingStallsNoOneAndIsDropped) {
  Serve serve("stuck", kSim);
  ASSERT_GT(serve.port(), 0) << serve.err();
  ASSERT_EQ(serve.post("/api/v1/enable").status, 200) << serve.err();
  // The stuck client: a small receive window, asks for 250 Hz, never reads.
  StreamClient stuck(serve.port(), "rate=250", "", 4096);
  ASSERT_TRUE(stuck.upgraded()) << stuck.head();
  StreamClient reader(serve.port(), "rate=50");
  ASSERT_TRUE(reader.upgraded()) << reader.head();
  std::vector<double> gaps_ms;
  auto last = Clock::now();
  double stop_ms = 0.0;
  const auto end = Clock::now() + 12s;
  bool dropped = false;
  while (Clock::now() < end) {
    const auto message = reader.next(2s);
    ASSERT_TRUE(message.has_value()) << "the reading client starved";
    if (message->value("type", "") != "state") {
      continue;
    }
    const auto now = Clock::now();
    gaps_ms.push_back(std::chrono::duration<double, std::milli>(now - last).count());
    last = now;
    if (gaps_ms.size() == 250) {
      const auto t0 = Clock::now();
      EXPECT_EQ(serve.post("/api/v1/stop").status, 200);
      stop_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    }
  }
  // The stuck one was dropped: its connection ends (what it has not read drained first).
  dropped = stuck.drained_to_close(20s);
  ASSERT_GT(gaps_ms.size(), 100U);
  gaps_ms.erase(gaps_ms.begin());  // the first one counts from before the handshake
  std::sort(gaps_ms.begin(), gaps_ms.end());
  const double p99 = gaps_ms[gaps_ms.size() * 99 / 100];
  std::printf(
      "[measure] stuck client attached: %zu state messages at 50 Hz, p99 gap %.1f ms, "
      "max %.1f ms, POST /stop %.1f ms, stuck client dropped: %s\n",
      gaps_ms.size(), p99, gaps_ms.back(), stop_ms, dropped ? "yes" : "no");
  EXPECT_TRUE(dropped) << serve.err();
  EXPECT_LT(p99, 200.0);  // generous: the period is 20 ms
  EXPECT_LT(stop_ms, 1000.0);
  // SIGTERM ends it promptly with the stuck one still connected.
  const auto t0 = Clock::now();
  serve.process().signal(SIGTERM);
  const int code = serve.process().wait(15s).value_or(-1);
  const double exit_s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("[measure] SIGTERM to exit with a stuck client: %.2f s\n", exit_s);
  EXPECT_EQ(code, 0) << serve.err();
  EXPECT_LT(exit_s, 8.0);
}

}  // namespace
}  // namespace kr210::server::test::access
