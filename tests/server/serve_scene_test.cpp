// Issue 26 through the API of `kr210ctl serve` on the simulator: the PTP that ran finger_left into
// shelf board 2 is refused before any motion, naming the part, the object and where along the
// path; and a collision made on purpose (serve --no-motion-check) is acknowledged while the
// contact lasts, the arm is moved out (only away from the contact, at the recovery speed) without
// a restart, and a pick-and-place then succeeds.
#include "kr210/control/motion.hpp"
#include "kr210/control/pick_place.hpp"
#include "kr210/control/scene_check.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "serve_process.hpp"
#include "shipped_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

// A namespace of its own: the unity build puts this file beside serve_sim_test.cpp.
namespace kr210::server::test::scene {
namespace {

using kr210::testing::shipped::robot;
using kr210::testing::shipped::scene;

const std::vector<std::string> kSimSpawn2 = {"--backend", "sim", "--rate", "250", "--spawn", "2"};
const Json kIssuePtp = {0, 0.3, -0.3, 0, 0.8, 0};

std::vector<std::string> with_no_check() {
  std::vector<std::string> a = kSimSpawn2;
  a.emplace_back("--no-motion-check");
  return a;
}

void enable(const Serve& serve) {
  const Response r = serve.post("/api/v1/enable");
  ASSERT_EQ(r.status, 200) << r.body << serve.err();
}

std::uint64_t queue(const Serve& serve, const std::string& path, const Json& body) {
  const Response r = serve.post(path, body);
  EXPECT_EQ(r.status, 202) << path << " " << body.dump() << ": " << r.body;
  return r.json().value("job", 0ULL);
}

control::JointVector joints(const Json& array) {
  control::JointVector q;
  for (int i = 0; i < 6; ++i) {
    q[i] = array.at(static_cast<std::size_t>(i)).get<double>();
  }
  return q;
}

double ptp_duration(const control::JointVector& from, const control::JointVector& to,
                    double speed) {
  control::JointState start;
  start.q = from;
  control::Trajectory t;
  EXPECT_EQ(control::plan_ptp(robot().model.limits, start, to, speed, t), control::PlanStatus::ok);
  return t.duration_s();
}

TEST(ServeSceneSim, ThePtpIntoTheShelfIsRefusedBeforeAnyMotion) {
  Serve serve("scene-refuse", kSimSpawn2);
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  const control::JointVector before = joints(serve.status().at("joints").at("position"));
  const Json job = serve.wait_job(
      queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"joints", kIssuePtp}, {"speed", 50}}));
  ASSERT_EQ(job.at("state"), "failed") << job.dump();
  const std::string error = job.at("error").get<std::string>();
  const Json& r = job.at("result");
  EXPECT_NE(error.find("refused before any motion"), std::string::npos) << error;
  EXPECT_TRUE(r.at("refused").get<bool>());
  const std::string part = r.at("part").get<std::string>();
  const std::string obstacle = r.at("obstacle").get<std::string>();
  EXPECT_FALSE(part.empty());
  EXPECT_EQ(obstacle.rfind("shelf.", 0), 0U) << obstacle;
  EXPECT_NE(error.find(part), std::string::npos) << error;
  EXPECT_NE(error.find(obstacle), std::string::npos) << error;
  EXPECT_GT(r.at("t_s").get<double>(), 0.0);
  EXPECT_GT(r.at("percent").get<double>(), 0.0);
  EXPECT_LE(r.at("percent").get<double>(), 100.0);
  EXPECT_DOUBLE_EQ(r.at("clearance_m").get<double>(), 0.01);
  std::printf("[measure] refused: %s\n", error.c_str());
  // Nothing moved, nothing latched.
  const Json s = serve.status();
  EXPECT_EQ(s.at("safety"), "ok");
  EXPECT_LT((joints(s.at("joints").at("position")) - before).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_TRUE(s.at("recovering").is_null());
  serve.process().signal(SIGTERM);
  EXPECT_EQ(serve.process().wait(30s), 0) << serve.err();
}

TEST(ServeSceneSim, ACollisionOnPurposeIsAcknowledgedMovedOutOfAndAPickPlaceThenSucceeds) {
  Serve serve("scene-recover", with_no_check());
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  const control::JointVector home = joints(serve.status().at("command").at("position"));
  // Unchecked, the PTP runs into the shelf: `collision` latches and the arm stops.
  Json job = serve.wait_job(
      queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"joints", kIssuePtp}, {"speed", 30}}));
  ASSERT_EQ(job.at("state"), "failed") << job.dump();
  Json s = serve.status();
  for (int i = 0; i < 100 && s.at("motion") != "idle"; ++i) {
    std::this_thread::sleep_for(20ms);
    s = serve.status();
  }
  ASSERT_EQ(s.at("safety"), "fault") << s.dump();
  ASSERT_EQ(s.at("fault").at("reason"), "collision") << s.dump();
  const std::string part = s.at("fault").at("part").get<std::string>();
  const std::string obstacle = s.at("fault").at("obstacle").get<std::string>();
  std::printf("[measure] collision: %s\n", s.at("fault").at("message").get<std::string>().c_str());

  // Acknowledged while the arm rests against the shelf: cleared, and recovering from it.
  Response r = serve.post("/api/v1/acknowledge");
  ASSERT_EQ(r.status, 200) << r.body;
  ASSERT_TRUE(r.json().at("cleared").get<bool>()) << r.body << serve.status().dump();
  std::this_thread::sleep_for(300ms);
  s = serve.status();
  EXPECT_EQ(s.at("safety"), "ok") << s.dump();
  ASSERT_TRUE(s.at("recovering").is_object()) << s.dump();
  EXPECT_EQ(s.at("recovering").at("object").get<std::string>().rfind("shelf.", 0), 0U) << s.dump();
  EXPECT_LT(s.at("recovering").at("clearance_m").get<double>(), 0.01) << s.dump();
  EXPECT_DOUBLE_EQ(s.at("recovering").at("speed_pct").get<double>(), 10.0);
  std::printf("[measure] recovering: %s (the collision: %s with %s)\n",
              s.at("recovering").dump().c_str(), part.c_str(), obstacle.c_str());

  // In the penetration no jog runs (it could not keep the distance the arm has): stopped short,
  // an event and no fault, the arm where it was.
  const control::JointVector stuck = joints(s.at("command").at("position"));
  const int stops_before = s.at("jog").at("stops").get<int>();
  for (int i = 0; i < 10; ++i) {
    r = serve.post("/api/v1/jog", Json{{"mode", "joint"}, {"axis", 1}, {"speed", -100}});
    ASSERT_EQ(r.status, 200) << r.body;
    std::this_thread::sleep_for(50ms);
  }
  std::this_thread::sleep_for(400ms);
  s = serve.status();
  EXPECT_EQ(s.at("safety"), "ok") << s.dump();
  EXPECT_GT(s.at("jog").at("stops").get<int>(), stops_before) << s.dump();
  EXPECT_LT((joints(s.at("command").at("position")) - stuck).cwiseAbs().maxCoeff(), 1e-3)
      << s.dump();

  // On into the shelf is refused (closer), with the arm left where it is.
  job = serve.wait_job(
      queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"joints", kIssuePtp}, {"speed", 10}}));
  ASSERT_EQ(job.at("state"), "failed") << job.dump();
  EXPECT_NE(job.at("error").get<std::string>().find("closer"), std::string::npos) << job.dump();
  EXPECT_TRUE(job.at("result").at("recovering").get<bool>()) << job.dump();
  EXPECT_EQ(serve.status().at("safety"), "ok");

  // Back home at "100 %": it runs at the recovery speed (10 %), without a fault.
  Json home_json = Json::array();
  for (int i = 0; i < 6; ++i) {
    home_json.push_back(home[i]);
  }
  job = serve.wait_job(
      queue(serve, "/api/v1/move", Json{{"type", "ptp"}, {"joints", home_json}, {"speed", 100}}));
  ASSERT_EQ(job.at("state"), "done") << job.dump() << serve.err();
  EXPECT_NEAR(job.at("result").at("duration_s").get<double>(), ptp_duration(stuck, home, 0.1),
              1e-6);
  s = serve.status();
  EXPECT_EQ(s.at("safety"), "ok") << s.dump();
  EXPECT_TRUE(s.at("recovering").is_null()) << s.dump();

  // No restart: the pick-and-place of the part at spawn 2 succeeds.
  const Json target = s.at("ground_truth").at("object").at("xyz");
  job = serve.wait_job(queue(serve, "/api/v1/pick-place", Json{{"target", target}}), 180s);
  ASSERT_EQ(job.at("state"), "done") << job.dump() << serve.err();
  EXPECT_TRUE(job.at("result").at("placed").get<bool>()) << job.dump();
  serve.process().signal(SIGTERM);
  EXPECT_EQ(serve.process().wait(30s), 0) << serve.err();
}

Json pose_json(const kinematics::Pose& p) {
  const Eigen::Vector3d x = p.translation();
  const Eigen::Vector3d rpy = kinematics::rpy_from_rotation(p.rotation());
  return Json{{"xyz", {x.x(), x.y(), x.z()}}, {"rpy", {rpy.x(), rpy.y(), rpy.z()}}};
}

// The issue's jog: "A1 +" held with the gripper in a shelf bay ran it into upright 3. The jog now
// stops short: no fault, an event naming the link and the upright, and the arm (measured, the
// simulator's ground truth) at least the clearance from the shelf.
TEST(ServeSceneSim, AJogInAShelfBayStopsShortOfTheUpright) {
  Serve serve("scene-jog", kSimSpawn2);
  ASSERT_GT(serve.port(), 0) << serve.err();
  enable(serve);
  // Into the empty bay of board 2 (spawn location 5, the part stands at 2) as pick-and-place
  // goes in: PTP to the pre-grasp, LIN to the grasp, both checked.
  const auto poses = control::pick_place_poses(scene(), Eigen::Vector3d(2.6, 0.0, 1.681));
  for (const auto& [type, pose] :
       {std::pair{"ptp", poses.pregrasp}, std::pair{"lin", poses.grasp}}) {
    const Json job = serve.wait_job(queue(
        serve, "/api/v1/move", Json{{"type", type}, {"pose", pose_json(pose)}, {"speed", 50}}));
    ASSERT_EQ(job.at("state"), "done") << job.dump();
  }
  // A1 + at 100 % for 1.5 s, renewed every 50 ms.
  const auto end = Clock::now() + 1500ms;
  while (Clock::now() < end) {
    const Response r =
        serve.post("/api/v1/jog", Json{{"mode", "joint"}, {"axis", 0}, {"speed", 100}});
    ASSERT_EQ(r.status, 200) << r.body;
    std::this_thread::sleep_for(50ms);
  }
  std::this_thread::sleep_for(600ms);
  const Json s = serve.status();
  EXPECT_EQ(s.at("safety"), "ok") << s.dump();
  EXPECT_TRUE(s.at("fault").is_null()) << s.dump();
  ASSERT_GE(s.at("jog").at("stops").get<int>(), 1) << s.dump();
  const std::string object = s.at("jog").at("last_stop").at("object").get<std::string>();
  EXPECT_EQ(object.rfind("shelf.upright", 0), 0U) << s.dump();
  // It turned towards the upright, and stopped at least the clearance from the scene.
  const control::JointVector q = joints(s.at("joints").at("position"));
  EXPECT_GT(q[0], 0.05) << s.dump();
  control::SceneCheck check(robot(), scene());
  const control::Clearance c = check.clearance(
      q, control::carry_at_opening(robot(), s.at("gripper").at("width").get<double>()));
  std::printf("[measure] jog stopped short: A1 %.3f rad, %s %.1f mm from %s (last stop: %s)\n",
              q[0], c.pair.part.c_str(), 1e3 * c.distance_m, c.pair.obstacle.c_str(),
              s.at("jog").at("last_stop").dump().c_str());
  EXPECT_GE(c.distance_m, 0.9 * scene().task.clearance_m);
  serve.process().signal(SIGTERM);
  EXPECT_EQ(serve.process().wait(30s), 0) << serve.err();
}

}  // namespace
}  // namespace kr210::server::test::scene
