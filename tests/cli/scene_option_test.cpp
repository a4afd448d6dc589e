// `kr210ctl plan` and `run` check every planned motion against the scene (issue 26): the PTP that
// ran finger_left into shelf board 2 is refused with exit 1, naming the part, the object and
// where along the path; --no-scene plans it for the bare arm; --scene takes another scene; and a
// clear run is not refused.
#include "cli_run.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <utility>

// A namespace of its own: the unity build puts this file beside the other CLI tests.
namespace kr210::cli_test::scene_option {
namespace {

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(Kr210ctlScene, PlanRefusesThePtpIntoTheShelfAndNoSceneAllowsIt) {
  const Output refused = run_split("plan ptp 0 0.3 -0.3 0 0.8 0");
  EXPECT_EQ(refused.status, 1) << refused.err;
  EXPECT_TRUE(refused.out.empty()) << "a refused plan prints no CSV";
  for (const char* word :
       {"refused", "shelf.board_2", "finger_", "0.010 m", "s into the motion", "%"}) {
    EXPECT_TRUE(contains(refused.err, word)) << word << " missing from: " << refused.err;
  }
  const Output bare = run_split("plan ptp 0 0.3 -0.3 0 0.8 0 --no-scene");
  EXPECT_EQ(bare.status, 0) << bare.err;
  EXPECT_TRUE(contains(bare.out, "t,q1")) << bare.out.substr(0, 80);
  // Another scene: the shelf 3 m further away is not in the way.
  const std::filesystem::path dir = scratch_dir("scene-option");
  const std::string far = (dir / "far.yaml").string();
  {
    std::ifstream in(KR210_SOURCE_DIR "/config/scene.yaml");
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    for (const auto& [from, to] : {std::pair{"  front_x: 2.49", "  front_x: 5.49"},
                                   std::pair{"  back_x: 2.91", "  back_x: 5.91"}}) {
      const auto at = yaml.find(from);
      ASSERT_NE(at, std::string::npos) << from;
      yaml.replace(at, std::string(from).size(), to);
    }
    std::ofstream(far) << yaml;
  }
  const Output moved = run_split("plan ptp 0 0.3 -0.3 0 0.8 0 --scene '" + far + "'");
  EXPECT_EQ(moved.status, 0) << moved.err;
  EXPECT_EQ(run_split("plan ptp 0 0 0 0 0.3 0 --scene /nonexistent.yaml").status, 2);
  EXPECT_EQ(run_split("plan ptp 0 0 0 0 0.3 0 --scene '" + far + "' --no-scene").status, 2);
}

TEST(Kr210ctlScene, RunRefusesAMoveIntoTheShelfBeforeItMoves) {
  const Output refused =
      run_split("run --backend sim --clock stepped --joints 0 0.3 -0.3 0 0.8 0 --json");
  EXPECT_EQ(refused.status, 1) << refused.err;
  const nlohmann::json j = parse_json(refused);
  ASSERT_TRUE(j["refused"].is_string()) << refused.out;
  EXPECT_TRUE(contains(j["refused"].get<std::string>(), "shelf.board_2")) << j["refused"];
  EXPECT_EQ(j["fault"], "none");
  const Output clear = run_split("run --backend sim --clock stepped --json");
  EXPECT_EQ(clear.status, 0) << clear.err;
  EXPECT_TRUE(parse_json(clear)["refused"].is_null()) << clear.out;
}

}  // namespace
}  // namespace kr210::cli_test::scene_option
