#pragma once
/// The runs of a telemetry file: where each pick-and-place run starts and ends and how it ended.
/// Offline set-up code for `kr210ctl pick-place` (which writes them), `plot`, `view` and
/// `telemetry` (which read them). Header-only, like telemetry_csv.hpp, so the tests use this code.
///
/// Two places carry them (README, "Telemetry"):
/// - columns `run` and `run_result` appended to every row by `kr210ctl pick-place`: the run's
///   1-based index in the file and its result code (RunResult), so the CSV alone marks the runs;
/// - a sidecar `<name>.runs.json` beside `<name>.csv` with what a number cannot say, the reason:
///   {"version":1,"telemetry":"<file name>","runs":[{"run":1,"spawn":1|null,"target":[x,y,z],
///    "t_start_s":..,"t_end_s":..,"first_cycle":N,"last_cycle":N,"result":"placed"|"failed"|
///    "refused"|"not_measured","placed":b,"reason":s|null,"failed_phase":s|null,
///    "cycle_time_s":..,"object_final":[x,y,z]|null}]}
/// The control loop is not involved: pick-place adds both after each run, from the run's own CSV.

#include "telemetry_csv.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <istream>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace kr210::telemetry {

/// How a run ended; the number is the `run_result` column (a file-format contract: append only).
enum class RunResult : int {
  placed = 0,        ///< the cylinder at rest in the bin (simulator ground truth)
  failed = 1,        ///< the run started and did not place it (see the reason)
  refused = 2,       ///< refused before any motion (unreachable, collision, ...)
  not_measured = 3,  ///< the sequence completed on a backend without ground truth
};

inline const char* run_result_name(RunResult result) {
  switch (result) {
    case RunResult::placed:
      return "placed";
    case RunResult::failed:
      return "failed";
    case RunResult::refused:
      return "refused";
    case RunResult::not_measured:
      return "not_measured";
  }
  return "unknown";
}

inline std::optional<RunResult> run_result_from_name(const std::string& name) {
  for (const auto r :
       {RunResult::placed, RunResult::failed, RunResult::refused, RunResult::not_measured})
    if (name == run_result_name(r))
      return r;
  return std::nullopt;
}

struct RunInfo {
  int run = 1;    ///< 1-based index in the file
  int spawn = 0;  ///< 1-based spawn location of the scene, 0 when the target was given as x y z
  std::array<double, 3> target_m{};
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  long long first_cycle = 0;
  long long last_cycle = 0;
  RunResult result = RunResult::failed;
  std::string reason;        ///< empty when placed
  std::string failed_phase;  ///< empty when none
  double cycle_time_s = 0.0;
  std::optional<std::array<double, 3>> object_final_m;
  bool has_details = false;  ///< from the sidecar (reason, target, ...), not only the columns

  /// "placed", or "FAILED in lift: the gripper lost the object", for people.
  std::string summary() const {
    if (result == RunResult::placed)
      return "placed";
    std::string text = result == RunResult::failed    ? "FAILED"
                       : result == RunResult::refused ? "REFUSED"
                                                      : "done (placement not measured)";
    if (!failed_phase.empty() && result == RunResult::failed)
      text += " in " + failed_phase;
    if (!reason.empty())
      text += ": " + reason;
    return text;
  }
};

/// `dir/name.runs.json` for `dir/name.csv` (any extension is replaced).
inline std::string runs_path(const std::string& telemetry_path) {
  return std::filesystem::path(telemetry_path).replace_extension(".runs.json").string();
}

/// Rows (and time and cycle) one run added to a merged file.
struct RunSpan {
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  long long first_cycle = 0;
  long long last_cycle = 0;
  std::size_t rows = 0;
};

/// Appends the rows of one run's CSV (`in`, as the controller wrote it) to `out`: time and cycle
/// continue from `offset_t`/`offset_cycle`, and every row gets the columns `run` and
/// `run_result`. Writes the header (with the two columns) when `write_header`. Advances the
/// offsets past the run by one period. Throws naming `name` when a row has no time or cycle.
inline RunSpan append_run_rows(std::istream& in, const std::string& name, std::ostream& out,
                               bool write_header, double& offset_t, long long& offset_cycle,
                               double period_s, int run, RunResult result) {
  std::string line;
  if (!std::getline(in, line))
    throw std::runtime_error(name + ": empty telemetry of a run");
  if (!line.empty() && line.back() == '\r')
    line.pop_back();
  if (write_header)
    out << line << ",run,run_result\n";
  RunSpan span;
  std::size_t line_no = 1;
  char prefix[64];
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, ",%d,%d\n", run, static_cast<int>(result));
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    if (line.empty())
      continue;
    const auto c1 = line.find(',');
    const auto c2 = c1 == std::string::npos ? c1 : line.find(',', c1 + 1);
    if (c2 == std::string::npos)
      throw std::runtime_error(name + ":" + std::to_string(line_no) + ": no t_s and cycle");
    const double t = std::stod(line.substr(0, c1)) + offset_t;
    const long long cycle = std::stoll(line.substr(c1 + 1, c2 - c1 - 1)) + offset_cycle;
    std::snprintf(prefix, sizeof prefix, "%.6f,%lld", t, cycle);
    out << prefix << std::string_view(line).substr(c2) << suffix;
    if (span.rows == 0) {
      span.t_start_s = t;
      span.first_cycle = cycle;
    }
    span.t_end_s = t;
    span.last_cycle = cycle;
    ++span.rows;
  }
  if (span.rows > 0) {
    offset_t = span.t_end_s + period_s;
    offset_cycle = span.last_cycle + 1;
  }
  return span;
}

inline nlohmann::ordered_json runs_to_json(const std::string& telemetry_name,
                                           const std::vector<RunInfo>& runs) {
  nlohmann::ordered_json doc = {{"version", 1}, {"telemetry", telemetry_name}};
  auto& list = doc["runs"] = nlohmann::ordered_json::array();
  for (const auto& r : runs) {
    nlohmann::ordered_json j;
    j["run"] = r.run;
    j["spawn"] = r.spawn > 0 ? nlohmann::ordered_json(r.spawn) : nlohmann::ordered_json(nullptr);
    j["target"] = r.target_m;
    j["t_start_s"] = r.t_start_s;
    j["t_end_s"] = r.t_end_s;
    j["first_cycle"] = r.first_cycle;
    j["last_cycle"] = r.last_cycle;
    j["result"] = run_result_name(r.result);
    j["placed"] = r.result == RunResult::placed;
    j["reason"] =
        r.reason.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(r.reason);
    j["failed_phase"] = r.failed_phase.empty() ? nlohmann::ordered_json(nullptr)
                                               : nlohmann::ordered_json(r.failed_phase);
    j["cycle_time_s"] = r.cycle_time_s;
    j["object_final"] = r.object_final_m ? nlohmann::ordered_json(*r.object_final_m) : nullptr;
    list.push_back(std::move(j));
  }
  return doc;
}

/// Writes the sidecar; throws naming the path when it cannot.
inline void write_runs(const std::string& path, const std::string& telemetry_name,
                       const std::vector<RunInfo>& runs) {
  std::ofstream out(path);
  if (!out || !(out << runs_to_json(telemetry_name, runs).dump(1) << '\n'))
    throw std::runtime_error(path + ": cannot write the runs of the telemetry");
}

/// Reads a sidecar; throws "<path>: runs[i].key: ..." on anything malformed.
inline std::vector<RunInfo> read_runs(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(path + ": cannot open");
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": not JSON: " + e.what());
  }
  std::vector<RunInfo> runs;
  if (!doc.is_object() || !doc.contains("runs") || !doc["runs"].is_array())
    throw std::runtime_error(path + ": expected {\"runs\":[...]}");
  for (std::size_t i = 0; i < doc["runs"].size(); ++i) {
    const auto& j = doc["runs"][i];
    const std::string where = path + ": runs[" + std::to_string(i) + "]";
    try {
      RunInfo r;
      r.run = j.at("run").get<int>();
      r.spawn = j.at("spawn").is_null() ? 0 : j.at("spawn").get<int>();
      r.target_m = j.at("target").get<std::array<double, 3>>();
      r.t_start_s = j.at("t_start_s").get<double>();
      r.t_end_s = j.at("t_end_s").get<double>();
      r.first_cycle = j.at("first_cycle").get<long long>();
      r.last_cycle = j.at("last_cycle").get<long long>();
      const auto name = j.at("result").get<std::string>();
      const auto result = run_result_from_name(name);
      if (!result)
        throw std::runtime_error("result '" + name + "' is none of placed, failed, refused, " +
                                 "not_measured");
      r.result = *result;
      r.reason = j.at("reason").is_null() ? "" : j.at("reason").get<std::string>();
      r.failed_phase =
          j.at("failed_phase").is_null() ? "" : j.at("failed_phase").get<std::string>();
      r.cycle_time_s = j.at("cycle_time_s").get<double>();
      if (!j.at("object_final").is_null())
        r.object_final_m = j.at("object_final").get<std::array<double, 3>>();
      r.has_details = true;
      runs.push_back(std::move(r));
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(where + ": " + e.what());
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(where + ": " + e.what());
    }
  }
  return runs;
}

/// The runs of `table` (read from `csv_path`): the sidecar's when it exists beside the file,
/// else from the `run`/`run_result` columns, else empty (a file of `kr210ctl run`, say).
inline std::vector<RunInfo> runs_of(const Table& table, const std::string& csv_path) {
  const std::string sidecar = runs_path(csv_path);
  if (std::filesystem::exists(sidecar))
    return read_runs(sidecar);
  std::vector<RunInfo> runs;
  if (!table.has("run") || !table.has("run_result"))
    return runs;
  const auto& t = table.column("t_s");
  const auto& cycle = table.column("cycle");
  const auto& run = table.column("run");
  const auto& result = table.column("run_result");
  for (std::size_t i = 0; i < table.rows(); ++i) {
    if (i == 0 || run[i] != run[i - 1]) {
      RunInfo r;
      r.run = static_cast<int>(run[i]);
      r.t_start_s = t[i];
      r.first_cycle = static_cast<long long>(cycle[i]);
      const int code = static_cast<int>(result[i]);
      r.result = code >= 0 && code <= 3 ? static_cast<RunResult>(code) : RunResult::failed;
      runs.push_back(r);
    }
    runs.back().t_end_s = t[i];
    runs.back().last_cycle = static_cast<long long>(cycle[i]);
  }
  return runs;
}

}  // namespace kr210::telemetry
