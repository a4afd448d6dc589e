#pragma once
/// --tool NAME, --base NAME and --frames FILE of the commands that take poses (fk, ik, plan lin,
/// plan circ, points): the named tool and base frames of config/frames.yaml (docs/programming.md).
/// Command-line code only (allocates, throws).

#include "command.hpp"
#include "kr210/config/frames.hpp"
#include "kr210/config/robot.hpp"

#include <filesystem>
#include <string>

namespace kr210::cli {

struct FrameOptions {
  std::string tool = config::kDefaultTool;
  std::string base = config::kDefaultBase;
  std::string file;  ///< empty: config/frames.yaml if it exists, else the built-in frames only
};

/// Adds --frames FILE and, with `select`, --tool NAME and --base NAME.
inline void add_frame_options(CLI::App& app, FrameOptions& opt, bool select = true) {
  app.add_option("--frames", opt.file,
                 "tool and base frames file (default: frames.yaml of the configuration folder)");
  if (select) {
    app.add_option("--tool", opt.tool, "tool frame: the TCP the pose is of (frames file)")
        ->capture_default_str();
    app.add_option("--base", opt.base, "base frame: the frame the pose is in (frames file)")
        ->capture_default_str();
  }
}

/// The frames of --frames (a ConfigError if it cannot be read), or of the default file.
inline config::FramesConfig load_frame_options(const FrameOptions& opt,
                                               const config::RobotConfig& robot) {
  if (!opt.file.empty()) {
    return config::load_frames(opt.file, robot);
  }
  const std::string path = config::default_frames_path();
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    return config::load_frames(path, robot);
  }
  return config::default_frames(robot);
}

/// The selected tool and base (an unknown name is bad input: exit 2, naming the known ones).
inline config::ToolBase selected_frames(const FrameOptions& opt, const config::RobotConfig& robot) {
  return config::select_frames(load_frame_options(opt, robot), robot, opt.tool, opt.base);
}

}  // namespace kr210::cli
