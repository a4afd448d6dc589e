// `kr210ctl serve` on the simulator, driven only through its API (HTTP and the WebSocket), the
// way an outside program drives it: enable, jog and the dead-man, PTP and LIN, pick-place at a
// position judged on the simulator's ground truth, a fault and its acknowledgement, job results,
// 401 without the token from a non-local peer, 4xx for malformed and oversized requests with the
// loop undisturbed, and the controlled stop on SIGTERM.
#include "kr210/config/robot.hpp"
#include "kr210/server/request.hpp"
#include "serve_process.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

namespace kr210::server::test {
namespace {

using kr210::testing::shipped::robot;

// A gentle rate for the shared test machine; the realtime clock as in production.
const std::vector<std::string> kSim = {"--backend", "sim", "--rate", "250"};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

double at(const Json& j, const char* group, const char* key, int i) {
  return j.at(group).at(key).at(static_cast<std::size_t>(i)).get<double>();
}

void enable(const Serve& serve) {
  const Response r = serve.post("/api/v1/enable");
  ASSERT_EQ(r.status, 200) << r.body << serve.err();
  ASSERT_TRUE(serve.status().at("enabled").get<bool>());
}

std::uint64_t queue(const Serve& serve, const std::string& path, const Json& body) {
  const Response r = serve.post(path, body);
  EXPECT_EQ(r.status, 202) << path << " " << body.dump() << ": " << r.body;
  return r.json().value("job", 0ULL);
}

/// Jogs with `body`, renewed every 50 ms for `duration`; the status right after the last renewal.
Json jog_for(const Serve& serve, const Json& body, std::chrono::milliseconds duration) {
  const auto end = Clock::now() + duration;
  Json last;
  while (Clock::now() < end) {
    const Response r = serve.post("/api/v1/jog", body);
    EXPECT_EQ(r.status, 200) << r.body;
    std::this_thread::sleep_for(50ms);
  }
  return serve.status();
}

TEST(ServeSim, EnableJogDeadmanPtpLinAndJobResults) {
  Serve serve("motion", kSim);
  ASSERT_GT(serve.port(), 0) << serve.err();
  Json s = serve.status();
  EXPECT_EQ(s.at("api"), 1);
  EXPECT_EQ(s.at("backend"), "sim");
  EXPECT_FALSE(s.at("enabled").get<bool>());
  // Nothing moves before enable.
  Response r = serve.post("/api/v1/move", Json{{"type", "ptp"}, {"joints", {0, 0, 0, 0, 0.5, 0}}});
  EXPECT_EQ(r.status, 409) << r.body;
  EXPECT_NE(r.json().value("error", "").find("enable"), std::string::npos) << r.body;
  enable(serve);

  // Jog joint 1 at 50 %: it moves while renewed and stops by itself within the dead-man time
  // after the last renewal (plus the ramp down).
  const double v = 0.5 * 0.25 * robot().model.limits.velocity_rad_s[0];
  const double a = 0.5 * robot().model.limits.acceleration_rad_s2[0];
  const double q0 = at(serve.status(), "joints", "position", 0);
  const Json renewed = jog_for(serve, Json{{"mode", "joint"}, {"axis", 0}, {"speed", 50}}, 1000ms);
  EXPECT_TRUE(renewed.at("jog").at("active").get<bool>());
  const double q_renewed = at(renewed, "command", "position", 0);
  EXPECT_GT(q_renewed - q0, 0.5 * v * 1.0) << "jogged " << q_renewed - q0 << " rad in 1 s";
  std::this_thread::sleep_for(800ms);
  const Json after = serve.status();
  EXPECT_FALSE(after.at("jog").at("active").get<bool>());
  EXPECT_DOUBLE_EQ(at(after, "command", "velocity", 0), 0.0);
  const double coast = at(after, "command", "position", 0) - q_renewed;
  // 0.2 s of dead-man at v, the ramp down v^2/2a, and 0.1 s for the status request's latency.
  const double coast_bound = v * (0.2 + 0.1) + v * v / (2.0 * a);
  std::printf(
      "[measure] jog: %.4f rad while renewed, %.4f rad after the last renewal (bound "
      "%.4f)\n",
      q_renewed - q0, coast, coast_bound);
  EXPECT_GE(coast, 0.0);
  EXPECT_LT(coast, coast_bound);
  std::this_thread::sleep_for(300ms);
  EXPECT_DOUBLE_EQ(at(serve.status(), "command", "position", 0),
                   at(after, "command", "position", 0));
  // An explicit stop ends a jog at once.
  ASSERT_EQ(serve.post("/api/v1/jog", Json{{"mode", "joint"}, {"axis", 1}, {"speed", -30}}).status,
            200);
  ASSERT_EQ(serve.post("/api/v1/jog", Json{{"mode", "stop"}}).status, 200);

  // PTP to joints.
  const Json target = {0.2, -0.3, 0.3, 0.1, 0.6, -0.2};
  Json job = serve.wait_job(
      queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"joints", target}, {"speed", 40}}));
  ASSERT_EQ(job.at("state"), "done") << job.dump();
  EXPECT_EQ(job.at("kind"), "move");
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(job.at("result").at("command").at(j).get<double>(), target[j].get<double>(), 1e-9);
    EXPECT_NEAR(job.at("result").at("joints").at(j).get<double>(), target[j].get<double>(), 2e-3);
  }

  // Cartesian jog along base +x: the TCP goes along x only.
  const Json before_cart = serve.status();
  const Json cart =
      jog_for(serve, Json{{"mode", "cartesian"}, {"frame", "base"}, {"linear", {40, 0, 0}}}, 800ms);
  std::this_thread::sleep_for(600ms);
  const Json after_cart = serve.status();
  const double dx = at(after_cart, "tcp", "xyz", 0) - at(before_cart, "tcp", "xyz", 0);
  const double dy = at(after_cart, "tcp", "xyz", 1) - at(before_cart, "tcp", "xyz", 1);
  const double dz = at(after_cart, "tcp", "xyz", 2) - at(before_cart, "tcp", "xyz", 2);
  std::printf("[measure] cartesian jog +x: dx %.4f dy %.4f dz %.4f m\n", dx, dy, dz);
  EXPECT_GT(dx, 0.04);
  EXPECT_LT(std::abs(dy), 0.1 * dx);
  EXPECT_LT(std::abs(dz), 0.1 * dx);
  (void)cart;

  // LIN to a pose 0.15 m lower and 0.1 m to the side, same orientation.
  const Json start = serve.status().at("tcp");
  Json pose = start;
  pose["xyz"][1] = start["xyz"][1].get<double>() + 0.10;
  pose["xyz"][2] = start["xyz"][2].get<double>() - 0.15;
  job = serve.wait_job(
      queue(serve, "/api/v1/move", Json{{"type", "lin"}, {"pose", pose}, {"speed", 50}}));
  ASSERT_EQ(job.at("state"), "done") << job.dump();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(at(job.at("result"), "tcp", "xyz", i), pose["xyz"][i].get<double>(), 3e-3);
    EXPECT_NEAR(at(job.at("result"), "tcp", "rpy", i), pose["rpy"][i].get<double>(), 5e-3);
  }

  // PTP to a pose (IK nearest the current joints).
  pose["xyz"][0] = pose["xyz"][0].get<double>() - 0.2;
  job = serve.wait_job(queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"pose", pose}}));
  ASSERT_EQ(job.at("state"), "done") << job.dump();
  EXPECT_NEAR(at(job.at("result"), "tcp", "xyz", 0), pose["xyz"][0].get<double>(), 3e-3);

  // An unreachable LIN fails with a reason; the gripper closes as a job of its own.
  const std::uint64_t far =
      queue(serve, "/api/v1/move",
            Json{{"type", "lin"}, {"pose", {{"xyz", {6.0, 0, 1}}, {"rpy", {0, 0, 0}}}}});
  const std::uint64_t grip = queue(serve, "/api/v1/gripper", Json{{"action", "close"}});
  job = serve.wait_job(far);
  EXPECT_EQ(job.at("state"), "failed") << job.dump();
  EXPECT_NE(job.at("error").get<std::string>().find("LIN refused"), std::string::npos)
      << job.dump();
  job = serve.wait_job(grip);
  ASSERT_EQ(job.at("state"), "done") << job.dump();
  EXPECT_LT(job.at("result").at("width").get<double>(), 0.11);
  EXPECT_TRUE(serve.status().at("gripper").at("closed").get<bool>());

  // The job list has every job, in order, with its state.
  const Json jobs = serve.get("/api/v1/jobs").json().at("jobs");
  ASSERT_EQ(jobs.size(), 5U) << jobs.dump();
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    EXPECT_EQ(jobs[i].at("id").get<std::uint64_t>(), i + 1);
  }
  EXPECT_EQ(serve.get("/api/v1/jobs/99").status, 404);
  EXPECT_EQ(serve.get("/api/v1/jobs/x").status, 404);

  serve.process().signal(SIGTERM);
  EXPECT_EQ(serve.process().wait(30s), 0) << serve.err();
}

TEST(ServeSim, PickPlaceAtAPositionIsPlacedOnTheGroundTruth) {
  Serve serve("pick", with(kSim, {"--spawn", "2"}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  // The "vision system": where the part is, from the simulator's ground truth.
  const Json truth = serve.status().at("ground_truth");
  ASSERT_TRUE(truth.is_object()) << "the sim backend exposes no ground truth";
  const Json target = truth.at("object").at("xyz");
  EXPECT_NEAR(target[1].get<double>(), 0.0, 0.01);  // spawn location 2
  EXPECT_FALSE(truth.at("in_bin").get<bool>());
  const Json job =
      serve.wait_job(queue(serve, "/api/v1/pick-place", Json{{"target", target}}), 180s);
  ASSERT_EQ(job.at("state"), "done") << job.dump() << serve.err();
  EXPECT_EQ(job.at("kind"), "pick-place");
  EXPECT_TRUE(job.at("result").at("placed").get<bool>()) << job.dump();
  EXPECT_TRUE(job.at("result").at("placement_measured").get<bool>());
  const Json after = serve.status();
  EXPECT_TRUE(after.at("ground_truth").at("in_bin").get<bool>()) << after.dump();
  EXPECT_EQ(after.at("safety"), "ok");
  std::printf("[measure] pick-place: cycle %.2f s, planning %.2f s, object at %s\n",
              job["result"]["cycle_time_s"].get<double>(),
              job["result"]["planning_time_s"].get<double>(),
              job["result"]["object_final"].dump().c_str());
}

// A pick-place that fails in motion names the phase it failed in (issue 31, item 4: "the motion
// failed in failed: grasp_missed"). The target floats above board 1: the gripper closes on nothing.
TEST(ServeSim, AFailedPickPlaceNamesThePhaseItFailedIn) {
  Serve serve("failed-phase", kSim);
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  const Json job = serve.wait_job(
      queue(serve, "/api/v1/pick-place", Json{{"target", Json::array({2.6, 0.9, 1.2})}}), 180s);
  ASSERT_EQ(job.at("state"), "failed") << job.dump() << serve.err();
  const std::string error = job.at("error").get<std::string>();
  EXPECT_EQ(error.find("failed in failed"), std::string::npos) << error;
  EXPECT_NE(error.find("the motion failed in grasp: grasp_missed"), std::string::npos) << error;
}

TEST(ServeSim, FaultIsReportedRefusesMotionAndIsAcknowledged) {
  Serve serve("fault", with(kSim, {"--debug-api"}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  StreamClient stream(serve.port(), "rate=20");
  ASSERT_TRUE(stream.upgraded());
  ASSERT_EQ(serve.post("/api/v1/debug/fault").status, 200);
  Json s;
  for (int i = 0; i < 100; ++i) {
    s = serve.status();
    if (s.at("safety") == "fault") {
      break;
    }
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_EQ(s.at("safety"), "fault") << s.dump();
  EXPECT_EQ(s.at("fault").at("reason"), "command_velocity_limit");
  EXPECT_EQ(s.at("fault").at("joint"), 0);
  EXPECT_NE(s.at("fault").at("message").get<std::string>().find("command_velocity_limit"),
            std::string::npos);
  // The fault is an event on the stream.
  bool seen = false;
  for (int i = 0; i < 200 && !seen; ++i) {
    const auto m = stream.next(2s);
    ASSERT_TRUE(m.has_value());
    seen = m->value("type", "") == "event" && m->value("kind", "") == "fault_latched";
  }
  EXPECT_TRUE(seen);
  // No motion while the fault is latched.
  Response r = serve.post("/api/v1/move", Json{{"type", "ptp"}, {"joints", {0, 0, 0, 0, 0.5, 0}}});
  EXPECT_EQ(r.status, 409) << r.body;
  r = serve.post("/api/v1/jog", Json{{"mode", "joint"}, {"axis", 0}, {"speed", 10}});
  EXPECT_EQ(r.status, 409) << r.body;
  r = serve.post("/api/v1/acknowledge");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_TRUE(r.json().at("cleared").get<bool>()) << r.body;
  s = serve.status();
  EXPECT_EQ(s.at("safety"), "ok");
  EXPECT_TRUE(s.at("fault").is_null());
  const Json job = serve.wait_job(
      queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"joints", {0, 0, 0, 0, 0.5, 0}}}));
  EXPECT_EQ(job.at("state"), "done") << job.dump();
}

TEST(ServeSim, StreamSendsStateAtTheRateAndEvents) {
  Serve serve("stream", kSim);
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  StreamClient stream(serve.port(), "rate=100");
  ASSERT_TRUE(stream.upgraded());
  const auto end = Clock::now() + 2s;
  int states = 0;
  std::uint64_t last_cycle = 0;
  while (Clock::now() < end) {
    const auto m = stream.next(1s);
    ASSERT_TRUE(m.has_value());
    if (m->value("type", "") == "state") {
      ++states;
      EXPECT_GE(m->at("cycle").get<std::uint64_t>(), last_cycle);
      last_cycle = m->at("cycle").get<std::uint64_t>();
      EXPECT_EQ(m->at("api"), 1);
    }
  }
  std::printf("[measure] stream: %d state messages in 2 s at rate=100\n", states);
  EXPECT_GT(states, 120);
  EXPECT_LT(states, 260);
  (void)queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"joints", {0.1, 0, 0, 0, 0.3, 0}}});
  bool accepted = false;
  bool job_done = false;
  const auto until = Clock::now() + 20s;
  while (Clock::now() < until && !(accepted && job_done)) {
    const auto m = stream.next(1s);
    if (!m || m->value("type", "") != "event") {
      continue;
    }
    accepted = accepted || m->value("kind", "") == "motion_accepted";
    job_done = job_done || (m->value("kind", "") == "job" && m->value("state", "") == "done");
  }
  EXPECT_TRUE(accepted);
  EXPECT_TRUE(job_done);
  StreamClient bad(serve.port(), "rate=fast");
  EXPECT_FALSE(bad.upgraded());
}

TEST(ServeSim, MalformedAndOversizedGet4xxAndLeaveTheLoopAlone) {
  Serve serve("malformed", kSim);
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  std::this_thread::sleep_for(600ms);
  const Json before = serve.status();
  const std::string big(100 * 1024, 'x');
  struct Case {
    std::string name;
    std::string bytes;
    int expect;  // 0: any 4xx
  };
  const std::string h =
      "Host: 127.0.0.1\r\nConnection: close\r\nContent-Type: application/json\r\n";
  std::vector<Case> cases = {
      {"bad json", "POST /api/v1/move HTTP/1.1\r\n" + h + "Content-Length: 9\r\n\r\n{\"type\":p",
       400},
      {"not an object", "POST /api/v1/jog HTTP/1.1\r\n" + h + "Content-Length: 5\r\n\r\n[1,2]",
       400},
      {"wrong type",
       "POST /api/v1/move HTTP/1.1\r\n" + h +
           "Content-Length: 27\r\n\r\n{\"type\":\"ptp\",\"joints\":\"a\"}",
       400},
      {"oversized body",
       "POST /api/v1/move HTTP/1.1\r\n" + h + "Content-Length: " + std::to_string(big.size()) +
           "\r\n\r\n" + big,
       413},
      {"oversized declared",
       "POST /api/v1/move HTTP/1.1\r\n" + h + "Content-Length: 999999999\r\n\r\n{}", 413},
      {"unknown path", "GET /api/v1/teleport HTTP/1.1\r\n" + h + "\r\n", 404},
      {"wrong method", "DELETE /api/v1/status HTTP/1.1\r\n" + h + "\r\n", 405},
      {"garbage request line", "\x01\x02 garbage\r\n\r\n", 0},
      {"huge header",
       "GET /api/v1/status HTTP/1.1\r\n" + h + "X-Big: " + std::string(40000, 'a') + "\r\n\r\n", 0},
      {"bad content length", "POST /api/v1/move HTTP/1.1\r\n" + h + "Content-Length: abc\r\n\r\n",
       0},
  };
  for (const Case& c : cases) {
    const Response r = raw_request("127.0.0.1", serve.port(), c.bytes);
    if (c.expect != 0) {
      EXPECT_EQ(r.status, c.expect) << c.name << ": " << r.head << "\n" << r.body;
      const Json body = r.json();
      EXPECT_TRUE(body.is_object() && body.contains("error")) << c.name << ": " << r.body;
    } else {
      EXPECT_TRUE(r.status >= 400 && r.status < 500) << c.name << ": " << r.status << " " << r.head;
    }
  }
  // A flood of them, then the loop is where it was: running, no fault, nothing moved.
  for (int i = 0; i < 300; ++i) {
    const Case& c = cases[static_cast<std::size_t>(i) % cases.size()];
    (void)raw_request("127.0.0.1", serve.port(), c.bytes, 2s);
  }
  std::this_thread::sleep_for(600ms);
  const Json after = serve.status();
  EXPECT_EQ(after.at("safety"), "ok");
  EXPECT_TRUE(after.at("enabled").get<bool>());
  EXPECT_GT(after.at("cycle").get<std::uint64_t>(), before.at("cycle").get<std::uint64_t>() + 100);
  EXPECT_EQ(after.at("command").at("position"), before.at("command").at("position"));
  const auto overruns = after.at("loop").at("overruns").get<std::uint64_t>() -
                        before.at("loop").at("overruns").get<std::uint64_t>();
  std::printf(
      "[measure] %zu malformed requests x 31: loop overruns during the flood %llu, "
      "cycles %llu\n",
      cases.size(), static_cast<unsigned long long>(overruns),
      static_cast<unsigned long long>(after.at("loop").at("cycles").get<std::uint64_t>()));
  EXPECT_EQ(after.at("loop").at("max_consecutive_overruns").get<std::uint64_t>() < 50, true);
  // The server still answers.
  EXPECT_EQ(serve.get("/api/v1/status").status, 200);
}

TEST(ServeSim, NonLocalPeerNeedsTheToken) {
  const auto address = non_loopback_ipv4();
  if (!address) {
    GTEST_SKIP() << "this host has no non-loopback IPv4 address to be a non-local peer from";
  }
  const std::string dir = temp_dir("token");
  const std::string token_file = dir + "/serve.token";
  ::unlink(token_file.c_str());
  Serve serve("token", with(kSim, {"--token-file", token_file}), "0.0.0.0:0");
  ASSERT_GT(serve.port(), 0) << serve.err();
  struct stat st {};
  ASSERT_EQ(::stat(token_file.c_str(), &st), 0) << "the token file was not created";
  EXPECT_EQ(st.st_mode & 0777, 0600U);
  std::string token = slurp(token_file);
  token.erase(token.find_last_not_of("\r\n") + 1);
  ASSERT_EQ(token.size(), 64U);

  Response r = serve.get("/api/v1/status", *address);
  EXPECT_EQ(r.status, 401) << r.head;
  EXPECT_NE(r.head.find("WWW-Authenticate: Bearer"), std::string::npos) << r.head;
  EXPECT_TRUE(r.json().contains("error"));
  r = serve.post("/api/v1/enable", Json::object(), *address);
  EXPECT_EQ(r.status, 401);
  EXPECT_FALSE(serve.status().at("enabled").get<bool>()) << "an unauthorised enable took effect";
  r = serve.get("/api/v1/status", *address, "Authorization: Bearer " + token + "0\r\n");
  EXPECT_EQ(r.status, 401);
  r = serve.get("/", *address);
  EXPECT_EQ(r.status, 401);
  r = serve.get("/api/v1/status", *address, "Authorization: Bearer " + token + "\r\n");
  EXPECT_EQ(r.status, 200) << r.body;
  r = serve.get("/api/v1/status");  // loopback: no token needed
  EXPECT_EQ(r.status, 200);
  // A second start reads the same token.
  serve.process().signal(SIGTERM);
  ASSERT_EQ(serve.process().wait(30s), 0) << serve.err();
  Serve again("token2", with(kSim, {"--token-file", token_file}), "0.0.0.0:0");
  ASSERT_GT(again.port(), 0) << again.err();
  r = again.get("/api/v1/status", *address, "Authorization: Bearer " + token + "\r\n");
  EXPECT_EQ(r.status, 200);
}

TEST(ServeSim, EveryDocumentedRouteAnswers) {
  Serve serve("routes", with(kSim, {"--debug-api"}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  for (const Route& route : routes()) {
    // Built by appends, not replace(): GCC 12 at -O3 reports a false -Wrestrict (PR 105329) for
    // replace() here, the one warning of a plain Release build.
    std::string path = route.path;
    if (const auto p = path.find("{id}"); p != std::string::npos) {
      std::string filled = path.substr(0, p);
      filled.append("1");
      filled.append(path, p + 4);
      path = std::move(filled);
    }
    const Response r = http("127.0.0.1", serve.port(), route.method, path,
                            std::string(route.method) == "POST" ? "{}" : "");
    EXPECT_NE(r.status, 0) << route.method << " " << path;
    EXPECT_NE(r.status, 405) << route.method << " " << path << ": " << r.body;
    if (path != "/api/v1/jobs/1") {
      EXPECT_NE(r.status, 404) << route.method << " " << path << ": " << r.body;
    }
    EXPECT_TRUE(r.json().is_object()) << route.method << " " << path << ": " << r.body;
  }
}

TEST(ServeSim, ServesThePendantPageFromWww) {
  const std::string www = temp_dir("www");
  std::ofstream(www + "/index.html") << "<!doctype html><title>pendant</title>";
  std::ofstream(www + "/app.js") << "console.log('kr210');";
  Serve serve("www", with(kSim, {"--www", www}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  Response r = serve.get("/");
  EXPECT_EQ(r.status, 200);
  EXPECT_NE(r.body.find("<title>pendant</title>"), std::string::npos) << r.body;
  EXPECT_NE(r.head.find("text/html"), std::string::npos) << r.head;
  r = serve.get("/pendant/");
  EXPECT_EQ(r.status, 200);
  r = serve.get("/pendant/app.js");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "console.log('kr210');");
  EXPECT_EQ(serve.get("/pendant/missing.js").status, 404);
  r = serve.get("/pendant/../../etc/passwd");
  EXPECT_TRUE(r.status >= 400 && r.status < 500) << r.status;
  EXPECT_EQ(r.body.find("root:"), std::string::npos);
  EXPECT_EQ(serve.get("/api/v2/status").status, 404);
}

TEST(ServeSim, SigtermStopsInControlWithTelemetryComplete) {
  const std::string dir = temp_dir("sigterm");
  const std::string telemetry = dir + "/serve.csv";
  ::unlink(telemetry.c_str());
  Serve serve("sigterm", with(kSim, {"--telemetry", telemetry, "--enable"}));
  ASSERT_GT(serve.port(), 0) << serve.err();
  for (int i = 0; i < 100 && !serve.status().at("enabled").get<bool>(); ++i) {
    std::this_thread::sleep_for(20ms);
  }
  (void)queue(serve, "/api/v1/move",
              Json{{"type", "ptp"}, {"joints", {1.0, -0.4, 0.5, 0.5, 1.0, 1.0}}, {"speed", 20}});
  std::this_thread::sleep_for(1500ms);
  const Json moving = serve.status();
  EXPECT_EQ(moving.at("motion"), "trajectory") << moving.dump();
  serve.process().signal(SIGTERM);
  ASSERT_EQ(serve.process().wait(30s), 0) << serve.err();
  const std::string err = serve.err();
  EXPECT_NE(err.find("controlled stop, drives disabled"), std::string::npos) << err;
  EXPECT_NE(err.find("stop_requested"), std::string::npos) << err;
  // Every cycle is in the file: the header and at least the cycles seen before the signal.
  std::ifstream in(telemetry);
  std::string line;
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    ++rows;
  }
  EXPECT_GT(rows, moving.at("cycle").get<std::size_t>()) << telemetry;
  EXPECT_EQ(err.find("incomplete"), std::string::npos) << err;
}

}  // namespace
}  // namespace kr210::server::test
