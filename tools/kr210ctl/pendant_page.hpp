#pragma once
/// The browser pendant's side of `kr210ctl serve`: where the built page is, and the robot and scene
/// geometry it draws (GET /api/v1/model). The page itself is tools/viewer/src/pendant, built by
/// tools/viewer/build into build/viewer/pendant/index.html of the checkout.

#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <string>

namespace kr210::cli {

/// The folder holding the pendant's index.html: `option` (serve's --www DIR) when not empty,
/// else $KR210_PENDANT_DIR, else the first ANCESTOR/share/kr210/pendant that holds index.html,
/// ANCESTOR being the running executable's folder and its parents: an installed PREFIX/bin/kr210ctl
/// finds PREFIX/share/kr210/pendant, the build tree carries BUILD/share/kr210/pendant (a link to
/// the checkout's build/viewer/pendant, cmake/install.cmake). No source path is compiled in.
/// std::nullopt when the page is not built (see pendant_missing_hint()). Reads the file system.
[[nodiscard]] std::optional<std::filesystem::path> find_pendant_dir(const std::string& option);

/// One line saying where the page was looked for and how to build it, for serve's log.
[[nodiscard]] std::string pendant_missing_hint();

/// GET /api/v1/model: {"api":1,"robot":{...},"scene":{...},"phases":[names]}, the "robot" and
/// "scene" objects in the layout `kr210ctl view` embeds in the replay page: robot.joints[6]
/// {name, origin[3] m, axis[3], lower, upper rad}, robot.gripper_joint.origin, robot.gripper
/// {base_box, finger_box, right_finger_origin, left_finger_origin [m], gap_at_zero [m]};
/// scene.shelf.boxes[{center, size}], scene.bin {center, outer_radius, inner_radius, z_min,
/// height, floor}, scene.cylinder {radius, length}, scene.obstacles[{name, shape "box" |
/// "cylinder", center [m], quat_xyzw, size [m] (box) | radius, length [m] (cylinder, axis = its
/// local z)}] (scene.yaml `obstacles:`). Set-up only (allocates).
[[nodiscard]] nlohmann::json pendant_model(const config::RobotConfig& robot,
                                           const config::SceneConfig& scene);

}  // namespace kr210::cli
