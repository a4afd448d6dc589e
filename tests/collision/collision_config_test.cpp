// The collision sections of the configuration: kr210.yaml `collision` and scene.yaml
// `obstacles`, loaded as strictly as the rest (file, key, line in every error).
#include "kr210/config/collision_model.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace {

using kr210::config::ConfigError;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

std::string edited(const std::string& text, const std::string& from, const std::string& to) {
  std::string out = text;
  const std::size_t at = out.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? out : out.replace(at, from.size(), to);
}

// The ConfigError of loading `text`, which must fail at `key` on the line holding `line_text`.
void expect_robot_error(const std::string& text, const std::string& key,
                        const std::string& line_text, const std::string& found) {
  try {
    (void)kr210::config::load_robot_from_string(text, "bad_robot.yaml");
    ADD_FAILURE() << "accepted; expected an error at " << key;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key_path(), key) << e.what();
    const auto at = text.find(line_text);
    ASSERT_NE(at, std::string::npos);
    EXPECT_EQ(e.line(), 1 + std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'))
        << e.what();
    EXPECT_NE(std::string(e.what()).find(found), std::string::npos) << e.what();
  }
}

void expect_scene_error(const std::string& text, const std::string& key, const std::string& found) {
  try {
    (void)kr210::config::load_scene_from_string(text, "bad_scene.yaml");
    ADD_FAILURE() << "accepted; expected an error at " << key;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key_path(), key) << e.what();
    EXPECT_GT(e.line(), 0);
    EXPECT_NE(std::string(e.what()).find(found), std::string::npos) << e.what();
  }
}

const std::string& robot_text() {
  static const std::string text = read_text(kr210::config::default_robot_path());
  return text;
}

const std::string& scene_text() {
  static const std::string text = read_text(kr210::config::default_scene_path());
  return text;
}

TEST(CollisionConfig, ShippedModelHasEveryLinkAndTheCheckedPairs) {
  const auto robot = kr210::config::load_robot(kr210::config::default_robot_path());
  const auto& links = robot.collision.links;
  EXPECT_EQ(links[0].kind, kr210::config::ShapeKind::box);
  EXPECT_TRUE(links[3].size_m.isApprox(Eigen::Vector3d(1.363, 0.477, 0.534)));
  EXPECT_TRUE(links[3].pose.translation().isApprox(Eigen::Vector3d(0.276, 0.054, -0.056)));
  // link_6: the disc as a cylinder along x, centred half its thickness out.
  EXPECT_EQ(links[6].kind, kr210::config::ShapeKind::cylinder);
  EXPECT_NEAR(links[6].radius_m, 0.099, 1e-12);
  EXPECT_NEAR(links[6].length_m, 0.037, 1e-12);
  EXPECT_TRUE(links[6].pose.translation().isApprox(Eigen::Vector3d(0.0185, 0, 0)));
  EXPECT_TRUE(
      (links[6].pose.linear() * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_EQ(robot.collision.self_pairs.size(), 17u);
  const auto shapes = kr210::config::robot_shapes(robot);
  EXPECT_TRUE(shapes[7].size_m.isApprox(robot.gripper.base_box_m));
  EXPECT_TRUE(shapes[8].pose.translation().isApprox(robot.gripper.right_finger_origin_m));
}

TEST(CollisionConfig, BadLinkShapesAndPairsAreRefused) {
  const std::string l3 =
      "{name: link_3, shape: box, center_m: [0.276, 0.054, -0.056], size_m: [1.363, 0.477, 0.534]}";
  expect_robot_error(edited(robot_text(), l3, "{name: link_3, shape: cone, center_m: [0, 0, 0]}"),
                     "collision.links[3].shape", "name: link_3, shape: cone", "cone");
  expect_robot_error(
      edited(robot_text(), "size_m: [1.363, 0.477, 0.534]", "size_m: [1.363, -0.477, 0.534]"),
      "collision.links[3].size_m[1]", "size_m: [1.363, -0.477", "-0.477");
  expect_robot_error(edited(robot_text(), "{name: link_3, shape: box", "{name: link_4, shape: box"),
                     "collision.links[3].name", "{name: link_4, shape: box, center_m: [0.276",
                     "link_4");
  expect_robot_error(edited(robot_text(), "radius_m: 0.099}", "radius_m: 0.099, lenght_m: 1}"),
                     "collision.links[6].lenght_m", "radius_m: 0.099, lenght_m", "lenght_m");
  // Adjacent parts always touch at their joint: never a checked pair.
  expect_robot_error(edited(robot_text(), "- [link_4, link_6]", "- [link_5, link_6]"),
                     "collision.self_pairs[15]", "- [link_5, link_6]", "adjacent");
  expect_robot_error(edited(robot_text(), "- [link_4, link_6]", "- [link_4, link_9]"),
                     "collision.self_pairs[15][1]", "- [link_4, link_9]", "link_9");
  expect_robot_error(edited(robot_text(), "- [link_4, link_6]", "- [link_6, base_link]"),
                     "collision.self_pairs[15]", "- [link_6, base_link]", "listed twice");
  expect_robot_error(edited(robot_text(), "\ncollision:\n", "\ncollisions:\n"), "collisions",
                     "collisions:", "collisions");
}

TEST(CollisionConfig, ObstaclesLoadAndBadOnesAreRefused) {
  const std::string with =
      edited(scene_text(), "obstacles: []",
             "obstacles:\n"
             "  - {name: pillar, shape: box, center: [1, 1, 1], size: [0.3, 0.3, 2]}\n"
             "  - {name: post, shape: cylinder, center: [-1, 0, 0.5], radius: 0.1,"
             " length: 1, rpy: [0, 0, 0.5]}\n");
  const auto scene = kr210::config::load_scene_from_string(with, "scene.yaml");
  ASSERT_EQ(scene.obstacles.size(), 2u);
  EXPECT_EQ(scene.obstacles[0].name, "pillar");
  EXPECT_TRUE(scene.obstacles[0].shape.size_m.isApprox(Eigen::Vector3d(0.3, 0.3, 2.0)));
  EXPECT_EQ(scene.obstacles[1].shape.kind, kr210::config::ShapeKind::cylinder);
  const auto shapes = kr210::config::scene_shapes(scene);
  EXPECT_EQ(shapes.front().name, "floor");
  EXPECT_EQ(shapes[1].name, "shelf.board_1");
  EXPECT_EQ(shapes[shapes.size() - 2].name, "obstacle.pillar");
  EXPECT_EQ(shapes.back().name, "obstacle.post");
  // No obstacles key at all: none.
  EXPECT_TRUE(
      kr210::config::load_scene_from_string(edited(scene_text(), "obstacles: []", ""), "scene.yaml")
          .obstacles.empty());

  expect_scene_error(edited(with, "size: [0.3, 0.3, 2]", "size: [0.3, 0.3]"), "obstacles[0].size",
                     "3");
  expect_scene_error(edited(with, "pillar, shape: box", "pillar, shape: sphere"),
                     "obstacles[0].shape", "sphere");
  expect_scene_error(edited(with, "name: post", "name: pillar"), "obstacles[1].name", "unique");
  expect_scene_error(edited(with, "name: post", "name: Post 2"), "obstacles[1].name", "Post 2");
  expect_scene_error(edited(with, "radius: 0.1,", "radius: 0.1, size: [1, 1, 1],"),
                     "obstacles[1].size", "size");
  expect_scene_error(edited(with, "center: [1, 1, 1]", "center: [1, .nan, 1]"),
                     "obstacles[0].center[1]", "nan");
}

}  // namespace
