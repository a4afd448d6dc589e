// kr210ctl pick-place: the product's job. Picks the target cylinder from the shelf and drops it
// into the bin, one fresh world per target.
//
//   kr210ctl pick-place [--backend sim|loopback|can] [--clock stepped|realtime]
//                       [--target N | --target-xyz X Y Z | --all] [--speed PCT]
//                       [--telemetry FILE] [--json] [--gripper-force N] [--remove-object-at S]
//                       [--scene FILE] [--config FILE] [--controller FILE]
//
// It prints one line per phase as it goes, then a summary per target. --json prints only
//   {"runs":[{"target":[x,y,z],"placed":bool,"reason":string|null,"cycle_time_s":..,
//             "object_final":[x,y,z]|null,"max_following_error_rad":..,"overruns":N,
//             "refused":bool,"failed_phase":string|null,"placement_measured":bool,
//             "route":"direct"|"via"|null (to the bin straight or through the via point),
//             "phases":[{"phase":"to_pregrasp","duration_s":..},...]}]}
// (progress then goes to stderr). "placed" is the simulator's ground truth: the cylinder at rest
// inside the bin's walls. Backends without ground truth (loopback, can) report placed false with
// placement_measured false and reason "not measured: ...".
// With several targets and --telemetry FILE, the runs are written one after the other into FILE
// (time and cycle continue across runs). Exit status: 0 every target placed (or, without ground
// truth, every sequence completed), 1 otherwise (also after SIGINT/SIGTERM, which stop the job in a
// controlled way: the job was not done), 2 bad arguments or configuration.
#include "backend_registry.hpp"
#include "cli_util.hpp"
#include "command.hpp"
#include "fail_safe.hpp"
#include "kr210/config/can.hpp"
#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/control/pick_place.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kr210/sim_backend/sim.hpp"
#include "pick_place_campaign.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>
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
  int target = 0;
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

std::string json_string(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string json_xyz(const Eigen::Vector3d& p) {
  return "[" + json_number(p.x()) + "," + json_number(p.y()) + "," + json_number(p.z()) + "]";
}

/// Appends one run's telemetry to `out`, continuing time and cycle after `offset_t`/`offset_cycle`.
/// Returns the last time and cycle written.
void append_telemetry(const std::string& part, std::ofstream& out, bool first, double& offset_t,
                      double& offset_cycle, double period_s) {
  std::ifstream in(part);
  if (!in) {
    throw std::runtime_error("cannot read the telemetry of a run: " + part);
  }
  std::string line;
  bool header = true;
  double last_t = offset_t;
  double last_cycle = offset_cycle;
  while (std::getline(in, line)) {
    if (header) {
      header = false;
      if (first) {
        out << line << '\n';
      }
      continue;
    }
    const auto c1 = line.find(',');
    const auto c2 = line.find(',', c1 + 1);
    if (c1 == std::string::npos || c2 == std::string::npos) {
      continue;
    }
    const double t = std::stod(line.substr(0, c1)) + offset_t;
    const double cycle = std::stod(line.substr(c1 + 1, c2 - c1 - 1)) + offset_cycle;
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%.6f,%.0f", t, cycle);
    out << buffer << line.substr(c2) << '\n';
    last_t = t;
    last_cycle = cycle;
  }
  offset_t = last_t + period_s;
  offset_cycle = last_cycle + 1.0;
}

int run(const PickPlaceCli& opt) {
  if (!(opt.speed_pct > 0.0 && opt.speed_pct <= 100.0)) {
    throw UsageError("--speed must be in (0, 100] percent");
  }
  const int choices =
      (opt.target != 0 ? 1 : 0) + (opt.target_xyz.empty() ? 0 : 1) + (opt.all ? 1 : 0);
  if (choices > 1) {
    throw UsageError("choose one of --target, --target-xyz and --all");
  }
  const config::RobotConfig robot =
      config::load_robot(opt.robot_path.empty() ? config::default_robot_path() : opt.robot_path);
  const config::SceneConfig scene = config::load_scene(opt.scene_path, robot);
  config::ControllerConfig cfg = config::load_controller(opt.controller_path);
  cfg.backend = opt.backend;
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
    indices.push_back(0);
  } else if (opt.target != 0) {
    if (opt.target < 1 || opt.target > static_cast<int>(spawns.size())) {
      throw UsageError("--target must be 1.." + std::to_string(spawns.size()));
    }
    targets.push_back(spawns[static_cast<std::size_t>(opt.target - 1)]);
    indices.push_back(opt.target);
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
  double offset_cycle = 0.0;
  if (!opt.telemetry.empty() && targets.size() > 1) {
    merged.open(opt.telemetry);
    if (!merged) {
      throw std::runtime_error("cannot write the telemetry file " + opt.telemetry);
    }
  }

  // SIGINT/SIGTERM stop the running target in a controlled way and skip the rest: the job was not
  // done, so the run fails (exit 1) with the signal as its reason. A crash stops the drives.
  FailSafe fail_safe;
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
    const FailSafe::Armed armed = fail_safe.arm(*hw);

    std::unique_ptr<RemoveObjectAt> remover;
    if (opt.remove_object_at_s >= 0.0) {
      auto* sim = dynamic_cast<sim::SimBackend*>(hw.get());
      if (sim == nullptr) {
        throw UsageError("--remove-object-at needs --backend sim");
      }
      remover = std::make_unique<RemoveObjectAt>(*sim, opt.remove_object_at_s);
    }

    config::ControllerConfig run_cfg = cfg;
    std::string part;
    if (opt.telemetry.empty()) {
      run_cfg.telemetry.enabled = false;
    } else {
      part = targets.size() > 1 ? opt.telemetry + ".part" : opt.telemetry;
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
      append_telemetry(part, merged, i == 0, offset_t, offset_cycle, cfg.period_s());
      std::remove(part.c_str());
    }
  }

  bool all_ok = results.size() == targets.size();  // a signal skipped the rest
  for (const auto& r : results) {
    all_ok &= r.placement_measured ? r.placed : (r.sequence_done && !r.refused);
  }

  if (opt.json) {
    std::string out = "{\"runs\":[";
    for (std::size_t i = 0; i < results.size(); ++i) {
      const auto& r = results[i];
      out += i ? "," : "";
      out += "{\"target\":" + json_xyz(r.target_m);
      out += ",\"placed\":" + std::string(json_bool(r.placed));
      out += ",\"reason\":" + (r.reason.empty() ? std::string("null") : json_string(r.reason));
      out += ",\"cycle_time_s\":" + json_number(r.cycle_time_s);
      out += ",\"object_final\":" +
             (r.object_final_m ? json_xyz(*r.object_final_m) : std::string("null"));
      out += ",\"max_following_error_rad\":" + json_number(r.max_following_error_rad);
      out += ",\"overruns\":" + std::to_string(r.overruns);
      out += ",\"refused\":" + std::string(json_bool(r.refused));
      out += ",\"failed_phase\":" + (r.failed_phase == control::Phase::idle
                                         ? std::string("null")
                                         : json_string(control::phase_name(r.failed_phase)));
      out += ",\"placement_measured\":" + std::string(json_bool(r.placement_measured));
      out += ",\"cycles\":" + std::to_string(r.cycles);
      out += ",\"route\":" +
             (r.refused ? std::string("null") : json_string(r.via_used ? "via" : "direct"));
      out += ",\"phases\":[";
      for (std::size_t k = 0; k < r.phases.size(); ++k) {
        out += k ? "," : "";
        out += "{\"phase\":" + json_string(control::phase_name(r.phases[k].phase)) +
               ",\"duration_s\":" + json_number(r.phases[k].duration_s) + "}";
      }
      out += "]}";
    }
    out += "]}";
    std::printf("%s\n", out.c_str());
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
      app.add_option("--backend", opt->backend, "sim | loopback | can")
          ->check(CLI::IsMember({"sim", "loopback", "can"}))
          ->capture_default_str();
      app.add_option("--clock", opt->clock, "stepped | realtime")
          ->check(CLI::IsMember({"stepped", "realtime"}))
          ->capture_default_str();
      auto* target = app.add_option("--target", opt->target, "spawn location 1..9");
      auto* xyz =
          app.add_option("--target-xyz", opt->target_xyz, "cylinder centre X Y Z [m]")->expected(3);
      auto* all = app.add_flag("--all", opt->all, "every spawn location in turn (the default)");
      target->excludes(xyz)->excludes(all);
      xyz->excludes(all);
      app.add_option("--speed", opt->speed_pct, "speed override [%], (0, 100]")
          ->capture_default_str();
      app.add_option("--telemetry", opt->telemetry, "write the per-cycle telemetry CSV here");
      app.add_flag("--json", opt->json, "print the result as JSON");
      app.add_option("--gripper-force", opt->gripper_force_n,
                     "cap the simulated grip force [N] (0: every grasp fails)");
      app.add_option("--remove-object-at", opt->remove_object_at_s,
                     "take the cylinder out of the simulated world at this loop time [s]");
      app.add_option("--scene", opt->scene_path, "scene file")->capture_default_str();
      app.add_option("--config", opt->robot_path, "robot file (default config/kr210.yaml)");
      app.add_option("--controller", opt->controller_path, "controller file")
          ->capture_default_str();
      add_can_config(app, opt->can_path);
      campaign::add_options(app, opt->campaign);
      return [opt] { return run(*opt); };
    });

}  // namespace
}  // namespace kr210::cli
