// kr210_synth_telemetry: writes a synthetic pick-and-place telemetry file (and the expected
// gripper positions as JSON) for the browser test and for trying the plots without a run.
#include "synthetic_telemetry.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <fstream>

int main(int argc, char** argv) {
  CLI::App app{"Synthetic kr210ctl telemetry: one pick-and-place from the shelf into the bin"};
  std::string csv_path;
  std::string expected_path;
  std::string robot_path = kr210::config::default_robot_path();
  std::string scene_path = kr210::config::default_scene_path();
  kr210::testing::SyntheticOptions options;
  app.add_option("csv", csv_path, "Telemetry CSV to write")->required();
  app.add_option("--expected", expected_path, "Also write the expected gripper positions (JSON)");
  app.add_option("--target", options.target, "Spawn location 1..9")->check(CLI::Range(1, 9));
  app.add_option("--overspeed", options.overspeed, "Speed factor (> 1 breaks the limits)");
  app.add_option("--seed", options.seed, "Noise seed");
  app.add_option("--config", robot_path, "Robot config")->check(CLI::ExistingFile);
  app.add_option("--scene", scene_path, "Scene config")->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);
  try {
    const auto robot = kr210::config::load_robot(robot_path);
    const auto scene = kr210::config::load_scene(scene_path);
    const auto run = kr210::testing::make_synthetic_run(robot, scene, options);
    std::ofstream(csv_path) << run.csv;
    if (!expected_path.empty())
      std::ofstream(expected_path) << kr210::testing::expected_json(run, scene);
    std::printf("%s: %zu rows, %.2f s\n", csv_path.c_str(), run.rows, run.duration_s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kr210_synth_telemetry: %s\n", e.what());
    return 1;
  }
  return 0;
}
