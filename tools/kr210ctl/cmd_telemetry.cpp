// kr210ctl telemetry FILE [--json]: checks and summarises a telemetry CSV written by the loop.
//
// Checks the header against the column contract (the leading columns, in order), that every row
// has one value per column and that `cycle` counts up by one. Prints the rows, the time span,
// the phases in order with their durations, the overruns, the largest following error and the
// largest wake-up latency and compute time.
// --json: {"rows":N,"columns":N,"contract_ok":true,"cycles_contiguous":true,"first_cycle":N,
//          "last_cycle":N,"duration_s":..,"overruns":N,"max_follow_err_rad":..,
//          "max_wakeup_latency_us":..,"max_compute_us":..,"final_phase":N,"final_safety":N}
// Exit 0 if the file meets the contract, 1 if not, 2 if it cannot be read.
#include "cli_util.hpp"
#include "command.hpp"
#include "kr210/control/phase.hpp"
#include "kr210/control/telemetry.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace kr210::cli {
namespace {

struct TelemetryOptions {
  std::string path;
  bool json = false;
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  std::string item;
  while (std::getline(in, item, ',')) {
    out.push_back(item);
  }
  if (!line.empty() && line.back() == ',') {
    out.emplace_back();
  }
  return out;
}

int run_telemetry(const TelemetryOptions& opt) {
  std::ifstream in(opt.path);
  if (!in) {
    throw UsageError("cannot read '" + opt.path + "'");
  }
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  const std::vector<std::string> contract = split(control::telemetry_csv_header());
  bool contract_ok = header.size() >= contract.size() &&
                     std::equal(contract.begin(), contract.end(), header.begin());
  const auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  std::uint64_t rows = 0, overruns = 0, bad_rows = 0;
  bool contiguous = true;
  double first_t = 0, last_t = 0, max_follow = 0, max_wake = 0, max_compute = 0;
  long long first_cycle = -1, last_cycle = -1;
  int phase = -1, safety = 0;
  double phase_start = 0;
  std::string phases;
  while (contract_ok && std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    if (cells.size() != header.size()) {
      ++bad_rows;
      continue;
    }
    std::vector<double> v(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      v[i] = std::strtod(cells[i].c_str(), nullptr);
    }
    const double t = v[col("t_s")];
    const auto cycle = static_cast<long long>(v[col("cycle")]);
    if (rows == 0) {
      first_t = t;
      first_cycle = cycle;
    } else if (cycle != last_cycle + 1) {
      contiguous = false;
    }
    last_t = t;
    last_cycle = cycle;
    const int p = static_cast<int>(v[col("phase")]);
    if (p != phase) {
      if (phase >= 0) {
        char item[96];
        std::snprintf(item, sizeof item, "%s %.3f s, ",
                      control::phase_name(static_cast<control::Phase>(phase)), t - phase_start);
        phases += item;
      }
      phase = p;
      phase_start = t;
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
    phases += item;
  }
  const bool ok = contract_ok && bad_rows == 0 && contiguous;
  if (opt.json) {
    std::printf(
        "{\"rows\":%llu,\"columns\":%zu,\"contract_ok\":%s,\"bad_rows\":%llu,"
        "\"cycles_contiguous\":%s,\"first_cycle\":%lld,\"last_cycle\":%lld,\"duration_s\":%s,"
        "\"overruns\":%llu,\"max_follow_err_rad\":%s,\"max_wakeup_latency_us\":%s,"
        "\"max_compute_us\":%s,\"final_phase\":%d,\"final_safety\":%d}\n",
        static_cast<unsigned long long>(rows), header.size(), json_bool(contract_ok),
        static_cast<unsigned long long>(bad_rows), json_bool(contiguous), first_cycle, last_cycle,
        json_number(last_t - first_t).c_str(), static_cast<unsigned long long>(overruns),
        json_number(max_follow).c_str(), json_number(max_wake).c_str(),
        json_number(max_compute).c_str(), phase, safety);
  } else {
    std::printf("%s: %s\n", opt.path.c_str(), ok ? "meets the telemetry contract" : "BROKEN");
    if (!contract_ok) {
      std::printf("  header does not start with the contract columns\n");
    }
    std::printf("  rows %llu (cycles %lld..%lld%s), %zu columns, %.3f s\n",
                static_cast<unsigned long long>(rows), first_cycle, last_cycle,
                contiguous ? "" : ", NOT contiguous", header.size(), last_t - first_t);
    if (bad_rows > 0) {
      std::printf("  %llu rows with the wrong number of values\n",
                  static_cast<unsigned long long>(bad_rows));
    }
    std::printf("  phases: %s\n", phases.c_str());
    std::printf(
        "  overruns %llu, max |follow_err| %.6f rad, max wake-up %.1f us, max compute %.1f us\n",
        static_cast<unsigned long long>(overruns), max_follow, max_wake, max_compute);
    std::printf("  final safety %d (0 ok, 1 stopping, 2 fault)\n", safety);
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
