#pragma once
// kr210ctl pick-place --random N [--seed S] [--jobs J] [--shard I/K]: a campaign of random
// targets over the shelf's graspable region, one simulated world per run, J runs at a time (J
// forked processes: ODE's stepping keeps process-global state).
// cmd_pick_place.cpp adds the options and hands over when --random is given.

#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>

namespace kr210::cli::campaign {

struct CampaignCli {
  int random = 0;          ///< N targets (0: not a campaign)
  std::uint32_t seed = 1;  ///< the targets' random seed (also the planner's)
  int jobs = 1;            ///< runs at a time, each job a process with its own world
  std::string shard;       ///< "I/K": every K-th target from index I (0-based)
};

/// Adds --random, --seed, --jobs, --shard to the pick-place subcommand.
void add_options(CLI::App& app, CampaignCli& cli);

struct CampaignSetup {
  const config::RobotConfig* robot = nullptr;
  const config::SceneConfig* scene = nullptr;
  config::ControllerConfig controller;
  double speed_fraction = 1.0;
  bool json = false;
  std::string backend = "sim";
};

/// Runs the campaign; prints one line per run (a JSON object per line with --json) and a summary.
/// Exit status: 0 every run placed, 1 otherwise; throws UsageError on bad options.
int run(const CampaignCli& cli, const CampaignSetup& setup);

}  // namespace kr210::cli::campaign
