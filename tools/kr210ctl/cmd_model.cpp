// kr210ctl model urdf [-o FILE] [--config FILE] [--frames FILE]: the configured robot as a URDF
// (links with inertias and collision primitives, joints with limits, the tool and base frames as
// fixed links; config/urdf.hpp), for RViz, Foxglove or MoveIt.
//
// Writes to stdout, or to FILE with -o. Exit status: 0, 1 when FILE cannot be written, 2 on bad
// arguments or a bad robot or frames file.
#include "cli_util.hpp"
#include "command.hpp"
#include "frames_cli.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/urdf.hpp"

#include <cstdio>
#include <fstream>
#include <memory>

namespace kr210::cli {
namespace {

struct ModelOptions {
  std::string output;
  std::string config;
  FrameOptions frames;
};

int run_model_urdf(const ModelOptions& opt) {
  const config::RobotConfig robot = config::load_robot(opt.config);
  const std::string text = config::urdf_text(robot, load_frame_options(opt.frames, robot));
  if (opt.output.empty() || opt.output == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fflush(stdout);
    return kExitOk;
  }
  std::ofstream file(opt.output, std::ios::binary | std::ios::trunc);
  file << text;
  file.close();
  if (!file) {
    std::fprintf(stderr, "kr210ctl model urdf: cannot write %s\n", opt.output.c_str());
    return kExitFailure;
  }
  std::fprintf(stderr, "kr210ctl model urdf: wrote %s (%zu bytes)\n", opt.output.c_str(),
               text.size());
  return kExitOk;
}

const Registrar cmd_model_registrar{
    "model", "the configured robot model: `model urdf` writes it as a URDF",
    [](CLI::App& app) -> Runner {
      app.require_subcommand(1);
      auto opt = std::make_shared<ModelOptions>();
      CLI::App* urdf = app.add_subcommand(
          "urdf", "write a URDF: links, inertias, collision primitives, joints, limits, frames");
      urdf->add_option("-o,--output", opt->output, "file to write (default: stdout)");
      add_robot_config(*urdf, opt->config);
      add_frame_options(*urdf, opt->frames, false);
      return [opt] { return run_model_urdf(*opt); };
    }};

}  // namespace
}  // namespace kr210::cli
