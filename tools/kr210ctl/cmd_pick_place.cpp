// kr210ctl pick-place: the product's job. Picks the target cylinder from the shelf and drops it
// into the bin, one fresh world per target.
//
//   kr210ctl pick-place [--backend sim|loopback|can] [--clock stepped|realtime]
//                       [--spawn N | --target-xyz X Y Z | --all] [--speed PCT]
//                       [--telemetry FILE] [--json] [--gripper-force N] [--remove-object-at S]
//                       [--scene FILE] [--config FILE] [--controller FILE] [--can-config FILE]
//
// --spawn N is the spawn location 1..9 of the scene (old name: --target N); the default is
// every location in turn (--all). --speed is the override in percent, 1 to 100; the run's
// timeout (60 s at 100 %) scales with it.
// It prints one line per phase as it goes, then a summary per target. --json prints only
//   {"runs":[{"target":[x,y,z],"placed":bool,"reason":string|null,"cycle_time_s":..,
//             "object_final":[x,y,z]|null,"max_following_error_rad":..,"overruns":N,
//             "refused":bool,"failed_phase":string|null,"placement_measured":bool,
//             "cycles":N (control cycles = telemetry rows of the run),
//             "route":"direct"|"via"|null (to the bin straight or through the via point),
//             "phases":[{"phase":"to_pregrasp","duration_s":..},...],
//             "spawn":N|null, "telemetry_error":string|null}],
//    "speed_percent":.., "backend":.., "clock":.., "telemetry":path|null}
// (progress and logs then go to stderr). "placed" is the simulator's ground truth: the cylinder
// at rest inside the bin's walls. Backends without ground truth (loopback, can) report placed
// false with placement_measured false and reason "not measured: ...".
// With --telemetry FILE, the runs are written one after the other into FILE (time and cycle
// continue across runs, columns `run` and `run_result` appended) and their results into
// FILE.runs.json (tools/plot/telemetry_runs.hpp; README "Telemetry"). Exit status: 0 every target
// placed (or, without ground truth, every sequence completed) and the telemetry written, 1
// otherwise (also when the backend fails to come up, e.g. no SocketCAN, and after SIGINT/SIGTERM,
// which stop the job in a controlled way: the job was not done), 2 bad arguments or
// configuration.
#include "../plot/telemetry_runs.hpp"
#include "backend_registry.hpp"
#include "cli_util.hpp"
#include "command.hpp"
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/fail_safe.hpp"
#include "kr210/control/pick_place.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kr210/sim_backend/sim.hpp"
#include "pick_place_campaign.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace kr210::cli {
namespace {

struct PickPlaceCli {
  std::string backend = "sim";
  std::string clock = "stepped";
  int spawn = 0;  // 1-based spawn location (range checked against the scene)
  bool spawn_given = false;
  std::vector<double> target_xyz;
  bool all = false;
  double speed_pct = 100.0;
  std::string telemetry;
  bool json = false;
  double gripper_force_n = -1.0;     // < 0: not set
  double remove_object_at_s = -1.0;  // < 0: never
  std::string scene_path = config::default_scene_path();
  std::string robot_path;
  std::string controller_path = config::default_controller_path();
  std::string can_path;            // empty: $KR210_CAN_CONFIG, else config/can.yaml
  campaign::CampaignCli campaign;  // --random N [--seed S] [--jobs J] [--shard I/K]
};

/// Takes the cylinder out of the simulated world at a given loop time (the slip test). Runs on the
/// control thread as the controller's cycle hook.
class RemoveObjectAt final : public control::CycleHook {
 public:
  RemoveObjectAt(sim::SimBackend& sim, double at_s) : sim_(sim), at_s_(at_s) {}
  void on_cycle(double t_s, const hal::JointState& /*measured*/,
                control::JointState& /*setpoint*/) noexcept override {
    if (!done_ && t_s >= at_s_) {
      sim_.remove_object();
      done_ = true;
    }
  }

 private:
  sim::SimBackend& sim_;
  double at_s_;
  bool done_ = false;
};

Json json_xyz(const Eigen::Vector3d& p) {
  return Json::array({p.x(), p.y(), p.z()});
}

telemetry::RunResult result_code(const control::PickPlaceResult& r) {
  if (r.placed)
    return telemetry::RunResult::placed;
  if (r.refused)
    return telemetry::RunResult::refused;
  return !r.placement_measured && r.sequence_done ? telemetry::RunResult::not_measured
                                                  : telemetry::RunResult::failed;
}

/// Appends the telemetry of run `i` (file `part`) to `out` with its run columns, and describes
/// the run for FILE.runs.json.
telemetry::RunInfo merge_run(const std::string& part, std::ofstream& out, std::size_t i, int spawn,
                             const control::PickPlaceResult& r, double& offset_t,
                             long long& offset_cycle, double period_s) {
  std::ifstream in(part);
  if (!in) {
    throw std::runtime_error("cannot read the telemetry of a run: " + part);
  }
  telemetry::RunInfo info;
  info.run = static_cast<int>(i) + 1;
  info.result = result_code(r);
  const auto span = telemetry::append_run_rows(in, part, out, i == 0, offset_t, offset_cycle,
                                               period_s, info.run, info.result);
  info.spawn = spawn;
  info.target_m = {r.target_m.x(), r.target_m.y(), r.target_m.z()};
  info.t_start_s = span.t_start_s;
  info.t_end_s = span.t_end_s;
  info.first_cycle = span.first_cycle;
  info.last_cycle = span.last_cycle;
  info.reason = r.reason;
  if (r.failed_phase != control::Phase::idle) {
    info.failed_phase = control::phase_name(r.failed_phase);
  }
  info.cycle_time_s = r.cycle_time_s;
  if (r.object_final_m) {
    info.object_final_m = {r.object_final_m->x(), r.object_final_m->y(), r.object_final_m->z()};
  }
  info.has_details = true;
  return info;
}

int run(const PickPlaceCli& opt) {
  if (!(opt.speed_pct >= kMinSpeedPercent && opt.speed_pct <= kMaxSpeedPercent)) {
    throw UsageError("--speed must be in [1, 100] percent");
  }
  const int choices =
      (opt.spawn_given ? 1 : 0) + (opt.target_xyz.empty() ? 0 : 1) + (opt.all ? 1 : 0);
  if (choices > 1) {
    throw UsageError("choose one of --spawn (--target), --target-xyz and --all");
  }
  if ((opt.backend == "can" || opt.backend == "rsi") && opt.clock != "realtime") {
    throw UsageError("--backend " + opt.backend +
                     " needs --clock realtime: the drives (or the KR C4) run in real time");
  }
  if (opt.remove_object_at_s >= 0.0 && opt.backend != "sim") {
    throw UsageError("--remove-object-at needs --backend sim");
  }
  if (opt.gripper_force_n >= 0.0 && opt.backend != "sim") {
    throw UsageError("--gripper-force needs --backend sim (the simulated gripper)");
  }
  const config::RobotConfig robot =
      config::load_robot(opt.robot_path.empty() ? config::default_robot_path() : opt.robot_path);
  const config::SceneConfig scene = config::load_scene(opt.scene_path, robot);
  config::ControllerConfig cfg = config::load_controller(opt.controller_path);
  cfg.backend = opt.backend;
  cfg.rate_hz = backend_rate_hz(cfg.backend, cfg.rate_hz);  // rsi: the KRC's cycle
  if (opt.campaign.random != 0) {
    if (choices > 0 || !opt.telemetry.empty()) {
      throw UsageError(
          "--random takes its own targets: not with --target, --target-xyz, --all "
          "or --telemetry");
    }
    cfg.telemetry.enabled = false;
    return campaign::run(opt.campaign,
                         {&robot, &scene, cfg, opt.speed_pct / 100.0, opt.json, opt.backend});
  }

  std::vector<Eigen::Vector3d> targets;
  std::vector<int> indices;  // 1-based spawn index, 0 for --target-xyz
  const auto& spawns = scene.target.spawn_locations_m;
  if (!opt.target_xyz.empty()) {
    const auto v = radians_from(opt.target_xyz, false, "--target-xyz");
    targets.emplace_back(v[0], v[1], v[2]);
    check_position(targets.back(), "--target-xyz");
    indices.push_back(0);
  } else if (opt.spawn_given) {
    if (opt.spawn < 1 || opt.spawn > static_cast<int>(spawns.size())) {
      throw UsageError("--spawn (--target) " + std::to_string(opt.spawn) +
                       " is not a spawn location of " + opt.scene_path + ": choose 1.." +
                       std::to_string(spawns.size()) + ", or --all for every one");
    }
    targets.push_back(spawns[static_cast<std::size_t>(opt.spawn - 1)]);
    indices.push_back(opt.spawn);
  } else {  // --all (also the default)
    for (std::size_t i = 0; i < spawns.size(); ++i) {
      targets.push_back(spawns[i]);
      indices.push_back(static_cast<int>(i) + 1);
    }
  }
  const bool realtime = opt.clock == "realtime";
  std::FILE* progress_out = opt.json ? stderr : stdout;

  std::ofstream merged;
  double offset_t = 0.0;
  long long offset_cycle = 0;
  std::vector<telemetry::RunInfo> run_infos;
  if (!opt.telemetry.empty()) {
    merged.open(opt.telemetry);
    if (!merged) {
      throw UsageError("--telemetry " + opt.telemetry + ": cannot open for writing");
    }
  }
  std::string merge_error;

  // SIGINT/SIGTERM/SIGHUP stop the running target in a controlled way and skip the rest: the job
  // was not done, so the run fails (exit 1) with the signal as its reason. A crash stops the
  // drives (control/fail_safe.hpp: each Controller arms its backend).
  control::install_fail_safe();
  std::vector<control::PickPlaceResult> results;
  for (std::size_t i = 0; i < targets.size() && control::stop_signal_received() == 0; ++i) {
    const Eigen::Vector3d& target = targets[i];
    BackendContext context;
    context.robot = &robot;
    context.scene_path = opt.scene_path;
    context.can_path = opt.can_path;
    context.clock = realtime ? ClockMode::realtime : ClockMode::stepped;
    context.period_s = cfg.period_s();
    std::ostringstream xyz;
    xyz.precision(17);
    xyz << target.x() << ',' << target.y() << ',' << target.z();
    context.options["target_xyz"] = xyz.str();
    if (opt.gripper_force_n >= 0.0) {
      context.options["gripper_force"] = std::to_string(opt.gripper_force_n);
    }
    std::ostringstream home;
    home.precision(17);
    for (int j = 0; j < 6; ++j) {
      home << (j ? "," : "") << scene.task.home_joints_rad[j];
    }
    context.options["initial_q"] = home.str();
    context.options["can_gripper"] = "ideal";
    auto hw = make_backend(opt.backend, context);

    std::unique_ptr<RemoveObjectAt> remover;
    if (opt.remove_object_at_s >= 0.0) {
      auto* sim = dynamic_cast<sim::SimBackend*>(hw.get());
      if (sim == nullptr) {
        throw std::logic_error("--backend sim did not make a sim::SimBackend");
      }
      remover = std::make_unique<RemoveObjectAt>(*sim, opt.remove_object_at_s);
    }

    config::ControllerConfig run_cfg = cfg;
    std::string part;
    if (opt.telemetry.empty()) {
      run_cfg.telemetry.enabled = false;
    } else {
      part = opt.telemetry + ".part";
      run_cfg.telemetry.enabled = true;
      run_cfg.telemetry.path = part;
    }

    std::fprintf(progress_out, "target %s%s (%.3f, %.3f, %.3f), %s backend, %s clock\n",
                 indices[i] != 0 ? std::to_string(indices[i]).c_str() : "xyz", "", target.x(),
                 target.y(), target.z(), opt.backend.c_str(), opt.clock.c_str());
    std::fflush(progress_out);
    control::PickPlaceOptions run_options;
    run_options.speed_fraction = opt.speed_pct / 100.0;
    run_options.realtime = realtime;
    run_options.extra_hook = remover.get();
    run_options.progress = [progress_out](const std::string& line) {
      std::fprintf(progress_out, "  %s\n", line.c_str());
      std::fflush(progress_out);
    };
    results.push_back(control::run_pick_place(robot, run_cfg, scene, *hw, target, run_options));
    if (merged.is_open()) {
      run_infos.push_back(merge_run(part, merged, i, indices[i], results.back(), offset_t,
                                    offset_cycle, cfg.period_s()));
      std::remove(part.c_str());
      merged.flush();
      if (!merged && merge_error.empty()) {
        merge_error = "telemetry: writing '" + opt.telemetry + "' failed after run " +
                      std::to_string(i + 1) + ": " + std::strerror(errno);
      }
    }
  }
  if (merged.is_open()) {
    merged.close();
    if (!merged && merge_error.empty()) {
      merge_error = "telemetry: closing '" + opt.telemetry + "' failed: " + std::strerror(errno);
    }
    const bool telemetry_ok =
        merge_error.empty() && std::all_of(results.begin(), results.end(),
                                           [](const auto& r) { return r.telemetry_error.empty(); });
    if (telemetry_ok) {  // no sidecar beside a file that failed (e.g. /dev/full.runs.json)
      telemetry::write_runs(telemetry::runs_path(opt.telemetry),
                            std::filesystem::path(opt.telemetry).filename().string(), run_infos);
    }
  }
  if (!merge_error.empty()) {
    std::fprintf(stderr, "kr210ctl pick-place: %s\n", merge_error.c_str());
  }

  // A signal skips the targets after the one it stopped.
  bool all_ok = merge_error.empty() && results.size() == targets.size();
  for (const auto& r : results) {
    all_ok &= r.placement_measured ? r.placed : (r.sequence_done && !r.refused);
    all_ok &= r.telemetry_error.empty();
  }

  if (opt.json) {
    Json runs = Json::array();
    for (std::size_t i = 0; i < results.size(); ++i) {
      const auto& r = results[i];
      Json phases = Json::array();
      for (const auto& phase : r.phases) {
        phases.push_back(
            {{"phase", control::phase_name(phase.phase)}, {"duration_s", phase.duration_s}});
      }
      runs.push_back(
          {{"target", json_xyz(r.target_m)},
           {"placed", r.placed},
           {"reason", r.reason.empty() ? Json(nullptr) : Json(r.reason)},
           {"cycle_time_s", r.cycle_time_s},
           {"object_final", r.object_final_m ? json_xyz(*r.object_final_m) : Json(nullptr)},
           {"max_following_error_rad", r.max_following_error_rad},
           {"overruns", r.overruns},
           {"refused", r.refused},
           {"failed_phase", r.failed_phase == control::Phase::idle
                                ? Json(nullptr)
                                : Json(control::phase_name(r.failed_phase))},
           {"placement_measured", r.placement_measured},
           {"cycles", r.cycles},
           {"route", r.refused ? Json(nullptr) : Json(r.via_used ? "via" : "direct")},
           {"phases", std::move(phases)},
           {"spawn", indices[i] != 0 ? Json(indices[i]) : Json(nullptr)},
           {"telemetry_error",
            r.telemetry_error.empty() ? Json(nullptr) : Json(r.telemetry_error)}});
    }
    Json out = {{"runs", std::move(runs)},
                {"speed_percent", opt.speed_pct},
                {"backend", opt.backend},
                {"clock", opt.clock},
                {"telemetry", opt.telemetry.empty() ? Json(nullptr) : Json(opt.telemetry)}};
    if (!merge_error.empty()) {
      out["telemetry_error"] = merge_error;
    }
    print_json(out);
  } else {
    std::printf("\nsummary (%s backend, %s clock, %.0f %% speed)\n", opt.backend.c_str(),
                opt.clock.c_str(), opt.speed_pct);
    std::printf("  %-3s %-22s %-10s %8s %10s %9s  %s\n", "#", "target [m]", "result", "cycle s",
                "max err", "overruns", "object at end / reason");
    int placed = 0;
    for (std::size_t i = 0; i < results.size(); ++i) {
      const auto& r = results[i];
      const char* verdict = r.placed                                   ? "placed"
                            : r.refused                                ? "refused"
                            : !r.placement_measured && r.sequence_done ? "done"
                                                                       : "FAILED";
      placed += r.placed ? 1 : 0;
      char where[64] = "-";
      if (r.object_final_m) {
        std::snprintf(where, sizeof(where), "(%.3f, %.3f, %.3f)", r.object_final_m->x(),
                      r.object_final_m->y(), r.object_final_m->z());
      }
      std::printf("  %-3s (%5.2f, %5.2f, %5.3f)  %-10s %8.2f %10.4f %9llu  %s%s%s\n",
                  indices[i] != 0 ? std::to_string(indices[i]).c_str() : "-", r.target_m.x(),
                  r.target_m.y(), r.target_m.z(), verdict, r.cycle_time_s,
                  r.max_following_error_rad, static_cast<unsigned long long>(r.overruns), where,
                  r.reason.empty() ? "" : ": ", r.reason.c_str());
    }
    std::printf("%d of %zu placed%s\n", placed, results.size(),
                opt.telemetry.empty() ? "" : (", telemetry " + opt.telemetry).c_str());
  }
  return all_ok ? kExitOk : kExitFailure;
}

const Registrar cmd_pick_place_registrar(
    "pick-place", "pick the target cylinder from the shelf and drop it into the bin",
    [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<PickPlaceCli>();
      app.add_option("--backend", opt->backend, "sim | loopback | can | rsi")
          ->check(CLI::IsMember({"sim", "loopback", "can", "rsi"}))
          ->capture_default_str();
      app.add_option("--clock", opt->clock, "stepped | realtime")
          ->check(CLI::IsMember({"stepped", "realtime"}))
          ->capture_default_str();
      auto* spawn = app.add_option("--spawn,--target", opt->spawn,
                                   "spawn location 1..9 of the scene (--target: old name)")
                        ->check(integer_in(-1'000'000, 1'000'000).description(""));
      auto* xyz = app.add_option("--target-xyz", opt->target_xyz, "cylinder centre X Y Z [m]")
                      ->expected(3)
                      ->check(position_value());
      auto* all = app.add_flag("--all", opt->all, "every spawn location in turn (the default)");
      spawn->excludes(xyz)->excludes(all);
      xyz->excludes(all);
      add_speed(app, opt->speed_pct);
      app.add_option("--telemetry", opt->telemetry, "write the per-cycle telemetry CSV here");
      app.add_flag("--json", opt->json, "print the result as JSON (progress goes to stderr)");
      app.add_option("--gripper-force", opt->gripper_force_n,
                     "cap the simulated grip force [N] (0: every grasp fails; sim only)")
          ->check(real_in(0.0, 10000.0, "N"));
      app.add_option("--remove-object-at", opt->remove_object_at_s,
                     "take the cylinder out of the simulated world at this loop time [s] (sim "
                     "only)")
          ->check(real_in(0.0, 86400.0, "s"));
      app.add_option("--scene", opt->scene_path, "scene file")->capture_default_str();
      app.add_option("--config", opt->robot_path, "robot file (default config/kr210.yaml)");
      app.add_option("--controller", opt->controller_path, "controller file")
          ->capture_default_str();
      add_can_config(app, opt->can_path);
      campaign::add_options(app, opt->campaign);
      return [opt, spawn] {
        opt->spawn_given = spawn->count() > 0;
        return run(*opt);
      };
    });

}  // namespace
}  // namespace kr210::cli
