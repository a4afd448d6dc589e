// kr210ctl pick-place --random: campaigns of random targets (see pick_place_campaign.hpp).
//
// Target i of a campaign is the i-th draw of control::random_shelf_targets(seed), whatever N,
// --shard or --jobs, so shards of one campaign spread over machines add up to the whole one:
//   parallel kr210ctl pick-place --random 1000 --seed 7 --shard {}/8 --json ::: 0 1 2 3 4 5 6 7
// With --json every run is one JSON object on its own line (index order within this process),
// the last line is {"summary":{...}}.
#include "pick_place_campaign.hpp"

#include "command.hpp"
#include "kr210/control/pick_place.hpp"
#include "kr210/sim_backend/sim.hpp"
#include "numbers.hpp"

#include <nlohmann/json.hpp>

#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <map>
#include <vector>

namespace kr210::cli::campaign {
namespace {

struct Shard {
  int index = 0;
  int count = 1;
};

Shard parse_shard(const std::string& text) {
  Shard s;
  if (text.empty()) {
    return s;
  }
  int consumed = 0;
  if (std::sscanf(text.c_str(), "%d/%d%n", &s.index, &s.count, &consumed) != 2 ||
      consumed != static_cast<int>(text.size()) || s.count < 1 || s.index < 0 ||
      s.index >= s.count) {
    throw UsageError("--shard must be I/K with 0 <= I < K, got '" + text + "'");
  }
  return s;
}

nlohmann::json xyz(const Eigen::Vector3d& p) {
  return nlohmann::json::array({p.x(), p.y(), p.z()});
}

/// The summary's key for a reason: the phase and the words before the first detail.
std::string reason_key(const nlohmann::json& run) {
  std::string text = run["reason"].is_string() ? run["reason"].get<std::string>() : "";
  const std::string prefix = "refused before motion: ";
  if (text.rfind(prefix, 0) == 0) {
    text = text.substr(prefix.size());
  }
  const auto cut = text.find_first_of(":(");
  if (cut != std::string::npos) {
    text = text.substr(0, cut);
  }
  while (!text.empty() && text.back() == ' ') {
    text.pop_back();
  }
  const std::string phase =
      run["failed_phase"].is_string() ? run["failed_phase"].get<std::string>() : "none";
  return phase + ": " + text;
}

nlohmann::json run_json(int index, const control::PickPlaceResult& r) {
  nlohmann::json j;
  j["index"] = index;
  j["target"] = xyz(r.target_m);
  j["placed"] = r.placed;
  j["refused"] = r.refused;
  j["reason"] = r.reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.reason);
  j["failed_phase"] = r.failed_phase == control::Phase::idle
                          ? nlohmann::json(nullptr)
                          : nlohmann::json(control::phase_name(r.failed_phase));
  j["cycle_time_s"] = r.cycle_time_s;
  j["planning_time_s"] = r.planning_time_s;
  j["route"] = r.refused ? nlohmann::json(nullptr) : nlohmann::json(r.via_used ? "via" : "direct");
  j["approach"] = r.refused ? nlohmann::json(nullptr)
                            : nlohmann::json{{"yaw_rad", r.approach.yaw_rad},
                                             {"backoff_m", r.approach.backoff_m},
                                             {"depth_m", r.approach.depth_m},
                                             {"height_m", r.approach.height_m}};
  j["object_final"] = r.object_final_m ? xyz(*r.object_final_m) : nlohmann::json(nullptr);
  j["max_following_error_rad"] = r.max_following_error_rad;
  j["overruns"] = r.overruns;
  j["cycles"] = r.cycles;
  return j;
}

/// One run in a fresh world, as its JSON line.
nlohmann::json run_one(const CampaignSetup& setup, std::uint32_t seed, int index,
                       const Eigen::Vector3d& target) {
  sim::SimOptions options;
  options.object_position_m = target;
  sim::SimBackend world(*setup.robot, *setup.scene, options);
  control::PickPlaceOptions run_options;
  run_options.speed_fraction = setup.speed_fraction;
  run_options.search.seed = seed;
  return run_json(index, control::run_pick_place(*setup.robot, setup.controller, *setup.scene,
                                                 world, target, run_options));
}

/// Job j of `jobs` in a child process: its runs (every jobs-th of `indices`) as JSON lines on
/// `fd`. ODE's stepping keeps global state, so parallel worlds live in separate processes.
[[noreturn]] void child(const CampaignSetup& setup, std::uint32_t seed,
                        const std::vector<int>& indices, const std::vector<Eigen::Vector3d>& all,
                        int j, int jobs, int fd) {
  int status = 0;
  for (std::size_t k = static_cast<std::size_t>(j); k < indices.size();
       k += static_cast<std::size_t>(jobs)) {
    nlohmann::json line;
    try {
      line = run_one(setup, seed, indices[k], all[static_cast<std::size_t>(indices[k])]);
    } catch (const std::exception& e) {
      line = {{"index", indices[k]}, {"error", e.what()}};
      status = 1;
    }
    const std::string text = line.dump() + "\n";
    std::size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
      if (n <= 0) {
        ::_exit(1);
      }
      done += static_cast<std::size_t>(n);
    }
    if (status != 0) {
      break;
    }
  }
  ::close(fd);
  ::_exit(status);
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) {
    return 0.0;
  }
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(p * static_cast<double>(values.size() - 1) + 0.5);
  return values[std::min(rank, values.size() - 1)];
}

}  // namespace

void add_options(CLI::App& app, CampaignCli& cli) {
  app.add_option("--random", cli.random,
                 "run N random targets of the graspable region (x 2.55..2.75 m, within 0.25 m of "
                 "a bay's centre line, on the three boards)")
      ->check(integer_in(1, 1'000'000));
  app.add_option("--seed", cli.seed, "random seed of --random (targets and planner)")
      ->check(integer_in(0, 4'294'967'295LL))
      ->capture_default_str();
  app.add_option("--jobs", cli.jobs, "--random: runs at a time, one simulated world each")
      ->check(integer_in(1, 64))
      ->capture_default_str();
  app.add_option("--shard", cli.shard,
                 "--random: only targets I, I+K, I+2K, ... (0 <= I < K), to split a campaign");
}

int run(const CampaignCli& cli, const CampaignSetup& setup) {
  if (cli.random < 1) {
    throw UsageError("--random needs N >= 1");
  }
  if (cli.jobs < 1 || cli.jobs > 64) {
    throw UsageError("--jobs must be 1..64");
  }
  if (cli.seed == 0) {
    throw UsageError("--seed must not be 0");
  }
  if (setup.backend != "sim") {
    throw UsageError("--random needs --backend sim (placement is judged by the simulator)");
  }
  const Shard shard = parse_shard(cli.shard);
  const auto all = control::random_shelf_targets(*setup.scene, cli.random, cli.seed);
  std::vector<int> indices;
  for (int i = shard.index; i < cli.random; i += shard.count) {
    indices.push_back(i);
  }

  std::vector<nlohmann::json> results(indices.size());
  std::size_t printed = 0;
  // Lines go out in index order as soon as every earlier run has finished.
  auto flush_ready = [&] {
    while (printed < indices.size() && !results[printed].is_null()) {
      const auto& r = results[printed];
      if (setup.json) {
        std::printf("%s\n", r.dump().c_str());
      } else {
        const auto& t = r["target"];
        std::printf("%5d (%.3f, %.3f, %.3f) %-8s %6.2f s  plan %5.1f ms  %s\n",
                    r["index"].get<int>(), t[0].get<double>(), t[1].get<double>(),
                    t[2].get<double>(),
                    r["placed"].get<bool>()    ? "placed"
                    : r["refused"].get<bool>() ? "refused"
                                               : "FAILED",
                    r["cycle_time_s"].get<double>(), 1e3 * r["planning_time_s"].get<double>(),
                    r["reason"].is_string() ? r["reason"].get<std::string>().c_str() : "");
      }
      std::fflush(stdout);
      ++printed;
    }
  };
  const int jobs =
      std::min<int>(cli.jobs, static_cast<int>(std::max<std::size_t>(1, indices.size())));
  if (jobs == 1) {
    for (std::size_t k = 0; k < indices.size(); ++k) {
      results[k] = run_one(setup, cli.seed, indices[k], all[static_cast<std::size_t>(indices[k])]);
      flush_ready();
    }
  } else {
    std::fflush(stdout);
    std::fflush(stderr);
    std::vector<pid_t> pids;
    std::vector<pollfd> fds;
    std::vector<std::string> pending(static_cast<std::size_t>(jobs));
    for (int j = 0; j < jobs; ++j) {
      int pipe_fds[2];
      if (::pipe(pipe_fds) != 0) {
        throw std::runtime_error("campaign: cannot create a pipe for a job");
      }
      const pid_t pid = ::fork();
      if (pid < 0) {
        throw std::runtime_error("campaign: cannot start a job process");
      }
      if (pid == 0) {
        ::close(pipe_fds[0]);
        for (const auto& f : fds) {
          ::close(f.fd);
        }
        child(setup, cli.seed, indices, all, j, jobs, pipe_fds[1]);
      }
      ::close(pipe_fds[1]);
      pids.push_back(pid);
      fds.push_back({pipe_fds[0], POLLIN, 0});
    }
    // index -> position in `indices`
    std::map<int, std::size_t> position;
    for (std::size_t k = 0; k < indices.size(); ++k) {
      position[indices[k]] = k;
    }
    std::string error;
    int open_pipes = jobs;
    while (open_pipes > 0) {
      if (::poll(fds.data(), fds.size(), -1) < 0) {
        if (errno == EINTR) {
          continue;
        }
        throw std::runtime_error("campaign: poll failed");
      }
      for (std::size_t j = 0; j < fds.size(); ++j) {
        if (fds[j].fd < 0 || fds[j].revents == 0) {
          continue;
        }
        char buffer[4096];
        const ssize_t n = ::read(fds[j].fd, buffer, sizeof(buffer));
        if (n <= 0) {
          ::close(fds[j].fd);
          fds[j].fd = -1;
          --open_pipes;
          continue;
        }
        pending[j].append(buffer, static_cast<std::size_t>(n));
        std::size_t eol = 0;
        while ((eol = pending[j].find('\n')) != std::string::npos) {
          nlohmann::json line = nlohmann::json::parse(pending[j].substr(0, eol));
          pending[j].erase(0, eol + 1);
          if (line.contains("error")) {
            error = line["error"].get<std::string>();
            continue;
          }
          if (!line.contains("index") || !line["index"].is_number_integer()) {
            throw std::runtime_error("campaign: a job sent a line without an index: " +
                                     line.dump());
          }
          const std::size_t at = position.at(line["index"].get<int>());
          results[at] = std::move(line);
        }
        flush_ready();
      }
    }
    bool children_ok = true;
    for (const pid_t pid : pids) {
      int status = 0;
      ::waitpid(pid, &status, 0);
      children_ok &= WIFEXITED(status) && WEXITSTATUS(status) == 0;
    }
    if (!error.empty()) {
      throw std::runtime_error("campaign: a run failed to set up: " + error);
    }
    if (!children_ok || printed != indices.size()) {
      throw std::runtime_error("campaign: a job process died before finishing its runs");
    }
  }

  int placed = 0;
  int refused = 0;
  int failed = 0;
  std::map<std::string, int> refused_by;
  std::map<std::string, int> failed_by;
  std::vector<double> cycle_times;
  std::vector<double> planning_times;
  for (const auto& r : results) {
    planning_times.push_back(r["planning_time_s"].get<double>());
    if (r["placed"].get<bool>()) {
      ++placed;
      cycle_times.push_back(r["cycle_time_s"].get<double>());
    } else if (r["refused"].get<bool>()) {
      ++refused;
      ++refused_by[reason_key(r)];
    } else {
      ++failed;
      ++failed_by[reason_key(r)];
    }
  }
  const double n = static_cast<double>(results.size());
  nlohmann::json summary;
  summary["runs"] = results.size();
  summary["placed"] = placed;
  summary["placed_fraction"] = n > 0 ? placed / n : 0.0;
  summary["refused"] = refused;
  summary["refused_by_reason"] = refused_by;
  summary["failed_in_motion"] = failed;
  summary["failed_by_reason"] = failed_by;
  summary["cycle_time_s"] = {
      {"p50", percentile(cycle_times, 0.5)},
      {"max",
       cycle_times.empty() ? 0.0 : *std::max_element(cycle_times.begin(), cycle_times.end())}};
  summary["planning_time_s"] = {
      {"p50", percentile(planning_times, 0.5)},
      {"max", planning_times.empty()
                  ? 0.0
                  : *std::max_element(planning_times.begin(), planning_times.end())}};
  summary["seed"] = cli.seed;
  summary["random"] = cli.random;
  summary["shard"] = {shard.index, shard.count};
  summary["jobs"] = jobs;
  if (setup.json) {
    std::printf("%s\n", nlohmann::json{{"summary", summary}}.dump().c_str());
  } else {
    std::printf(
        "\n%d of %zu placed, %d refused, %d failed in motion; cycle time p50 %.2f s, max "
        "%.2f s; planning p50 %.1f ms, max %.1f ms\n",
        placed, results.size(), refused, failed, summary["cycle_time_s"]["p50"].get<double>(),
        summary["cycle_time_s"]["max"].get<double>(),
        1e3 * summary["planning_time_s"]["p50"].get<double>(),
        1e3 * summary["planning_time_s"]["max"].get<double>());
    for (const auto& [why, count] : refused_by) {
      std::printf("  refused %3d  %s\n", count, why.c_str());
    }
    for (const auto& [why, count] : failed_by) {
      std::printf("  FAILED  %3d  %s\n", count, why.c_str());
    }
  }
  return placed == static_cast<int>(results.size()) ? kExitOk : kExitFailure;
}

}  // namespace kr210::cli::campaign
