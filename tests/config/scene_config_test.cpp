// config/scene.yaml: the shipped file matches docs/kr210-model.md, and errors name the key.
#include "kr210/config/scene.hpp"

#include "kr210/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include "config_text.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using kr210::config::test::read_text;
using kr210::config::test::replaced;

using kr210::config::ConfigError;
using kr210::config::load_scene;
using kr210::config::load_scene_from_string;

std::string shipped_scene_text() {
  return read_text(kr210::config::default_scene_path());
}

TEST(SceneConfig, ShippedFileHasTheReferenceScene) {
  const auto scene = load_scene(kr210::config::default_scene_path());
  ASSERT_EQ(scene.target.spawn_locations_m.size(), 9u);
  // kr210.md: 1 (2.6, 0.9, 0.911) ... 9 (2.6, -0.9, 2.445); z = board top + 0.125.
  EXPECT_TRUE(scene.target.spawn_locations_m[0].isApprox(Eigen::Vector3d(2.6, 0.9, 0.911)));
  EXPECT_TRUE(scene.target.spawn_locations_m[8].isApprox(Eigen::Vector3d(2.6, -0.9, 2.445)));
  EXPECT_DOUBLE_EQ(scene.target.radius_m, 0.05);
  EXPECT_DOUBLE_EQ(scene.target.length_m, 0.25);
  EXPECT_DOUBLE_EQ(scene.target.mass_kg, 0.05);
  EXPECT_DOUBLE_EQ(scene.shelf.front_x_m, 2.49);
  EXPECT_DOUBLE_EQ(scene.shelf.back_x_m, 2.91);
  EXPECT_EQ(scene.shelf.board_tops_m.size(), 4u);
  EXPECT_DOUBLE_EQ(scene.bin.outer_radius_m, 0.5);
  EXPECT_TRUE(scene.bin.center_xy_m.isApprox(Eigen::Vector2d(0.0, 2.5)));
}

TEST(SceneConfig, ShelfBoxesAndBaysFollowTheBoardsAndUprights) {
  const auto scene = load_scene(kr210::config::default_scene_path());
  const auto boxes = scene.shelf.boxes();
  ASSERT_EQ(boxes.size(), 8u);  // 4 boards + 4 uprights
  EXPECT_NEAR(boxes[0].center_m.z() + 0.5 * boxes[0].size_m.z(), 0.789, 1e-12);
  EXPECT_NEAR(boxes[0].size_m.y(), 2.8, 1e-12);
  EXPECT_NEAR(boxes[4].center_m.y(), -1.35, 1e-12);
  const auto bays = kr210::config::shelf_bays(scene.shelf);
  ASSERT_EQ(bays.size(), 9u);  // 3 levels x 3 bays
  EXPECT_NEAR(bays[0].y_min_m, -1.3, 1e-12);
  EXPECT_NEAR(bays[0].y_max_m, -0.5, 1e-12);
  EXPECT_NEAR(bays[4].floor_z_m, 1.556, 1e-12);
  EXPECT_NEAR(bays[4].ceiling_z_m, 2.2225, 1e-12);
  // Every spawn location stands on a bay floor, inside the bay.
  for (const auto& p : scene.target.spawn_locations_m) {
    bool inside = false;
    for (const auto& bay : bays) {
      inside |= p.y() > bay.y_min_m && p.y() < bay.y_max_m &&
                std::abs(p.z() - scene.target.length_m / 2 - bay.floor_z_m) < 0.005;
    }
    EXPECT_TRUE(inside) << p.transpose();
  }
}

TEST(SceneConfig, UnknownKeyIsNamedWithItsLine) {
  const auto text = replaced(shipped_scene_text(), "  settle_time:", "  setle_time:");
  try {
    (void)load_scene_from_string(text, "scene.yaml");
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("setle_time"), std::string::npos) << error.what();
    EXPECT_GT(error.line(), 0);
  }
}

TEST(SceneConfig, OutOfRangeAndInconsistentValuesAreRefused) {
  EXPECT_THROW(
      (void)load_scene_from_string(
          replaced(shipped_scene_text(), "outer_radius: 0.5", "outer_radius: 0.4"), "s.yaml"),
      ConfigError);
  EXPECT_THROW((void)load_scene_from_string(
                   replaced(shipped_scene_text(), "solver_iterations: 20", "solver_iterations: 0"),
                   "s.yaml"),
               ConfigError);
  EXPECT_THROW(
      (void)load_scene_from_string(
          replaced(shipped_scene_text(), "board_tops: [0.789, 1.556", "board_tops: [1.556, 0.789"),
          "s.yaml"),
      ConfigError);
  EXPECT_THROW((void)load_scene_from_string(
                   replaced(shipped_scene_text(), "home_joints: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
                            "home_joints: [0.0, 0.0, 0.0]"),
                   "s.yaml"),
               ConfigError);
}

}  // namespace
