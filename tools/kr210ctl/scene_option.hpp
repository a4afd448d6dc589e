#pragma once
/// `--scene FILE` and `--no-scene` of the commands that plan motions (plan, run): every planned
/// PTP and LIN is checked over its whole path against the scene (control::SceneCheck, the check
/// of pick-and-place: the same collision model, clearance and sample step) before it is printed or
/// run; --no-scene plans for the bare arm. Command-line code only (allocates, throws).

#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/scene_check.hpp"

#include <CLI/CLI.hpp>

#include <memory>
#include <string>

namespace kr210::cli {

struct SceneOption {
  std::string path;  ///< empty: config/scene.yaml
  bool none = false;
};

inline void add_scene_option(CLI::App& app, SceneOption& opt) {
  auto* scene = app.add_option("--scene", opt.path,
                               "scene the motion is checked against (default: config/scene.yaml)");
  app.add_flag("--no-scene", opt.none, "no scene check: plan for the bare arm")->excludes(scene);
}

/// The scene check of the option, or nullptr with --no-scene. Throws config::ConfigError on a bad
/// scene file (a usage error: exit 2).
inline std::unique_ptr<control::SceneCheck> make_scene_check(const SceneOption& opt,
                                                             const config::RobotConfig& robot) {
  if (opt.none) {
    return nullptr;
  }
  const config::SceneConfig scene =
      config::load_scene(opt.path.empty() ? config::default_scene_path() : opt.path, robot);
  return std::make_unique<control::SceneCheck>(robot, scene);
}

}  // namespace kr210::cli
