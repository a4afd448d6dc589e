// kr210ctl telemetry FILE [--json]: checks and summarises a telemetry CSV written by the loop.
//
// Checks the header against the column contract (the leading columns, in order), that every row
// has one value per column, that every value is a finite number, that time never goes back and
// that `cycle` counts up by one; the first problem of each kind is named by line and column.
// Prints the rows, the time span, the phases in order with their durations, the overruns, the
// largest following error, wake-up latency and compute time, and the runs of a pick-and-place
// file with each run's result (columns `run`/`run_result`, reasons from FILE.runs.json).
// --json: {"rows":N,"columns":N,"contract_ok":b,"bad_rows":N,"bad_values":N,
//          "time_backwards":N,"problems":[s,..],"cycles_contiguous":b,"first_cycle":N,
//          "last_cycle":N,"duration_s":..,"overruns":N,"max_follow_err_rad":..,
//          "max_wakeup_latency_us":..,"max_compute_us":..,"final_phase":N,"final_safety":N,
//          "runs":[{"run":N,"t_start_s":..,"t_end_s":..,"result":s,"placed":b,"reason":s|null,
//                   "failed_phase":s|null}]}
// Exit 0 if the file meets the contract, 1 if not, 2 if it cannot be read.
#include "../plot/telemetry_runs.hpp"
#include "command.hpp"
#include "kr210/control/phase.hpp"
#include "kr210/control/telemetry.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kr210::cli {
namespace {

constexpr std::size_t kTelemetryTextWidth = 100;  // columns of the text summary's wrapped lines

struct TelemetryOptions {
  std::string path;
  bool json = false;
};

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out.push_back(line.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos)
      return out;
    start = comma + 1;
  }
}

/// A finite number spanning all of `text`, or nothing ("abc", "nan", "inf", "1.5x", "").
std::optional<double> parse_finite(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t'))
    text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '\r'))
    text.remove_suffix(1);
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || error != std::errc() || end != text.data() + text.size() ||
      !std::isfinite(value))
    return std::nullopt;
  return value;
}

int run_telemetry(const TelemetryOptions& opt) {
  std::ifstream in(opt.path);
  if (!in) {
    throw UsageError("cannot read '" + opt.path + "'");
  }
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r')
    line.pop_back();
  std::vector<std::string> header;
  for (const auto name : split_fields(line))
    header.emplace_back(name);
  std::vector<std::string> contract;
  const std::string contract_header = control::telemetry_csv_header();  // the views point here
  for (const auto name : split_fields(contract_header))
    contract.emplace_back(name);
  const bool contract_ok = header.size() >= contract.size() &&
                           std::equal(contract.begin(), contract.end(), header.begin());
  const auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t run_col = col("run");
  const std::size_t result_col = col("run_result");
  const bool has_runs = run_col < header.size() && result_col < header.size();

  std::uint64_t rows = 0, overruns = 0, bad_rows = 0, bad_values = 0, backwards = 0;
  std::vector<std::string> problems;  // the first of each kind, with line and column
  const auto problem = [&](std::uint64_t& count, const std::string& text) {
    if (count++ == 0)
      problems.push_back(opt.path + ":" + text);
  };
  bool contiguous = true;
  double first_t = 0, last_t = 0, max_follow = 0, max_wake = 0, max_compute = 0;
  long long first_cycle = -1, last_cycle = -1;
  int phase = -1, safety = 0;
  double phase_start = 0;
  std::vector<std::string> phases;       // "name duration", in order
  std::vector<telemetry::RunInfo> runs;  // from the columns; details from the sidecar below
  std::size_t line_no = 1;
  std::vector<double> v;
  while (contract_ok && std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    if (line.empty())
      continue;
    const auto cells = split_fields(line);
    if (cells.size() != header.size()) {
      problem(bad_rows, std::to_string(line_no) + ": " + std::to_string(cells.size()) +
                            " values; the header has " + std::to_string(header.size()));
      continue;
    }
    v.assign(cells.size(), 0.0);
    bool row_ok = true;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const auto value = parse_finite(cells[i]);
      if (!value) {
        problem(bad_values, std::to_string(line_no) + ": column '" + header[i] + "': '" +
                                std::string(cells[i]) + "' is not a finite number");
        row_ok = false;
        continue;
      }
      v[i] = *value;
    }
    if (!row_ok)
      continue;
    const double t = v[col("t_s")];
    const auto cycle = static_cast<long long>(v[col("cycle")]);
    if (rows == 0) {
      first_t = t;
      first_cycle = cycle;
    } else {
      if (cycle != last_cycle + 1)
        contiguous = false;
      if (t < last_t) {
        char text[128];
        std::snprintf(text, sizeof text, "%zu: column 't_s': %.6f goes back in time (after %.6f)",
                      line_no, t, last_t);
        problem(backwards, text);
      }
    }
    last_t = t;
    last_cycle = cycle;
    const int p = static_cast<int>(v[col("phase")]);
    if (p != phase) {
      if (phase >= 0) {
        char item[96];
        std::snprintf(item, sizeof item, "%s %.3f s",
                      control::phase_name(static_cast<control::Phase>(phase)), t - phase_start);
        phases.emplace_back(item);
      }
      phase = p;
      phase_start = t;
    }
    if (has_runs) {
      const int run = static_cast<int>(v[run_col]);
      if (runs.empty() || runs.back().run != run) {
        telemetry::RunInfo info;
        info.run = run;
        info.t_start_s = t;
        info.first_cycle = cycle;
        const int code = static_cast<int>(v[result_col]);
        info.result = code >= 0 && code <= 3 ? static_cast<telemetry::RunResult>(code)
                                             : telemetry::RunResult::failed;
        runs.push_back(info);
      }
      runs.back().t_end_s = t;
      runs.back().last_cycle = cycle;
    }
    safety = static_cast<int>(v[col("safety")]);
    for (int j = 1; j <= 6; ++j) {
      const std::string name = "follow_err_" + std::to_string(j);
      max_follow = std::max(max_follow, std::abs(v[col(name.c_str())]));
    }
    max_wake = std::max(max_wake, v[col("wakeup_latency_us")]);
    max_compute = std::max(max_compute, v[col("compute_us")]);
    overruns += v[col("overrun")] != 0.0 ? 1 : 0;
    ++rows;
  }
  if (phase >= 0) {
    char item[96];
    std::snprintf(item, sizeof item, "%s (last)",
                  control::phase_name(static_cast<control::Phase>(phase)));
    phases.emplace_back(item);
  }
  // The reasons live in the sidecar; it must describe the same runs as the columns.
  const std::string sidecar = telemetry::runs_path(opt.path);
  std::uint64_t sidecar_problems = 0;
  if (contract_ok && std::filesystem::exists(sidecar)) {
    try {
      const auto details = telemetry::read_runs(sidecar);
      if (!has_runs) {
        problem(sidecar_problems, "1: " + sidecar + " exists, but the file has no run columns");
      } else if (details.size() != runs.size()) {
        problem(sidecar_problems, "1: " + sidecar + " lists " + std::to_string(details.size()) +
                                      " runs, the rows " + std::to_string(runs.size()));
      } else {
        for (std::size_t i = 0; i < runs.size(); ++i) {
          if (details[i].run != runs[i].run || details[i].result != runs[i].result ||
              details[i].first_cycle != runs[i].first_cycle) {
            problem(sidecar_problems, "1: " + sidecar + ": run " + std::to_string(runs[i].run) +
                                          " disagrees with the rows");
          }
        }
        if (sidecar_problems == 0)
          runs = details;
      }
    } catch (const std::runtime_error& e) {
      problem(sidecar_problems, std::string("1: ") + e.what());
    }
  }
  const bool ok = contract_ok && bad_rows == 0 && bad_values == 0 && backwards == 0 && contiguous &&
                  sidecar_problems == 0;
  if (opt.json) {
    nlohmann::json j;
    j["rows"] = rows;
    j["columns"] = header.size();
    j["contract_ok"] = contract_ok;
    j["bad_rows"] = bad_rows;
    j["bad_values"] = bad_values;
    j["time_backwards"] = backwards;
    j["problems"] = problems;
    j["cycles_contiguous"] = contiguous;
    j["first_cycle"] = first_cycle;
    j["last_cycle"] = last_cycle;
    j["duration_s"] = last_t - first_t;
    j["overruns"] = overruns;
    j["max_follow_err_rad"] = max_follow;
    j["max_wakeup_latency_us"] = max_wake;
    j["max_compute_us"] = max_compute;
    j["final_phase"] = phase;
    j["final_safety"] = safety;
    auto& list = j["runs"] = nlohmann::json::array();
    for (const auto& r : runs) {
      list.push_back({{"run", r.run},
                      {"t_start_s", r.t_start_s},
                      {"t_end_s", r.t_end_s},
                      {"result", telemetry::run_result_name(r.result)},
                      {"placed", r.result == telemetry::RunResult::placed},
                      {"reason", r.reason.empty() ? nlohmann::json() : nlohmann::json(r.reason)},
                      {"failed_phase", r.failed_phase.empty() ? nlohmann::json()
                                                              : nlohmann::json(r.failed_phase)}});
    }
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("%s: %s\n", opt.path.c_str(), ok ? "meets the telemetry contract" : "BROKEN");
    if (!contract_ok) {
      std::printf("  header does not start with the contract columns\n");
    }
    for (const auto& p : problems) {
      std::printf("  %s\n", p.c_str());
    }
    std::printf("  rows %llu (cycles %lld..%lld%s), %zu columns, %.3f s\n",
                static_cast<unsigned long long>(rows), first_cycle, last_cycle,
                contiguous ? "" : ", NOT contiguous", header.size(), last_t - first_t);
    if (bad_rows > 0) {
      std::printf("  %llu rows with the wrong number of values\n",
                  static_cast<unsigned long long>(bad_rows));
    }
    if (bad_values > 0) {
      std::printf("  %llu values that are not finite numbers\n",
                  static_cast<unsigned long long>(bad_values));
    }
    // A file of nine pick-and-place runs has 72 phases: wrapped, not one line of 1500 columns.
    std::string line = "  phases:";
    for (std::size_t i = 0; i < phases.size(); ++i) {
      const std::string item = " " + phases[i] + (i + 1 < phases.size() ? "," : "");
      if (line.size() + item.size() > kTelemetryTextWidth && line.size() > 4) {
        std::printf("%s\n", line.c_str());
        line = "   ";
      }
      line += item;
    }
    std::printf("%s\n", line.c_str());
    std::printf(
        "  overruns %llu, max |follow_err| %.6f rad, max wake-up %.1f us, max compute %.1f us\n",
        static_cast<unsigned long long>(overruns), max_follow, max_wake, max_compute);
    std::printf("  final safety %d (0 ok, 1 stopping, 2 fault)\n", safety);
    if (!runs.empty()) {
      int placed = 0;
      for (const auto& r : runs)
        placed += r.result == telemetry::RunResult::placed ? 1 : 0;
      std::printf("  runs %zu, %d placed:\n", runs.size(), placed);
      for (const auto& r : runs)
        std::printf("    run %d  t %8.3f .. %8.3f s  %s\n", r.run, r.t_start_s, r.t_end_s,
                    r.summary().c_str());
    }
  }
  return ok ? kExitOk : kExitFailure;
}

const Registrar cmd_telemetry_registrar(
    "telemetry", "check and summarise a telemetry CSV file", [](CLI::App& app) -> Runner {
      auto opt = std::make_shared<TelemetryOptions>();
      app.add_option("file", opt->path, "telemetry CSV")->required();
      app.add_flag("--json", opt->json, "one JSON object on stdout");
      return [opt] { return run_telemetry(*opt); };
    });

}  // namespace
}  // namespace kr210::cli
