#pragma once
/// Reading a kr210ctl telemetry CSV (the loop's `--telemetry` file) for the offline tools:
/// `kr210ctl plot`, `kr210ctl view` and their tests. Header-only so that the tests use the very
/// code the commands use. Offline set-up code: allocates and throws std::runtime_error with the
/// file, line and column of the problem.
///
/// The format is the telemetry contract: one header row of column names, then one row per control
/// cycle, all numeric, time [s] in the first column. Columns are found by name, so columns
/// appended later are accepted and ignored.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace kr210::telemetry {

/// The columns every telemetry file has, in contract order.
inline std::vector<std::string> contract_columns() {
  std::vector<std::string> names = {"t_s", "cycle", "phase", "safety"};
  for (const char* group : {"q_cmd_", "qd_cmd_", "qdd_cmd_", "q_", "qd_", "follow_err_"})
    for (int j = 1; j <= 6; ++j)
      names.push_back(group + std::to_string(j));
  for (const char* name :
       {"gripper_opening_m", "gripper_holding", "obj_x", "obj_y", "obj_z", "obj_qx", "obj_qy",
        "obj_qz", "obj_qw", "wakeup_latency_us", "compute_us", "overrun"})
    names.emplace_back(name);
  return names;
}

/// A whole telemetry file, column-major: `column(name)[row]`.
class Table {
 public:
  Table() = default;
  Table(std::vector<std::string> names, std::vector<std::vector<double>> columns)
      : names_(std::move(names)), columns_(std::move(columns)) {}

  std::size_t rows() const { return columns_.empty() ? 0 : columns_.front().size(); }
  const std::vector<std::string>& names() const { return names_; }
  bool has(std::string_view name) const {
    return std::find(names_.begin(), names_.end(), name) != names_.end();
  }
  /// The column called `name`; throws naming the file's columns when there is none.
  const std::vector<double>& column(std::string_view name) const {
    const auto it = std::find(names_.begin(), names_.end(), name);
    if (it == names_.end())
      throw std::runtime_error("telemetry has no column '" + std::string(name) + "'");
    return columns_[static_cast<std::size_t>(it - names_.begin())];
  }
  /// Joint column `<group>_<joint>` with joint 1..6, e.g. joint("qd_cmd", 3).
  const std::vector<double>& joint(std::string_view group, int joint) const {
    return column(std::string(group) + "_" + std::to_string(joint));
  }

 private:
  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;
};

namespace detail {

inline std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos)
      break;
    start = comma + 1;
  }
  return fields;
}

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

}  // namespace detail

/// Parses telemetry text; `name` stands for the file in messages. Requires every contract column,
/// equal field counts, finite numbers and non-decreasing time.
inline Table parse(std::istream& in, const std::string& name) {
  std::string line;
  if (!std::getline(in, line))
    throw std::runtime_error(name + ": empty file; expected a telemetry CSV header row");
  std::vector<std::string> names;
  for (const auto field : detail::split_commas(line))
    names.emplace_back(detail::trim(field));
  for (const auto& required : contract_columns()) {
    if (std::find(names.begin(), names.end(), required) == names.end())
      throw std::runtime_error(name + ":1: header has no column '" + required +
                               "'; is this a kr210ctl --telemetry file?");
  }
  if (names.front() != "t_s")
    throw std::runtime_error(name + ":1: first column is '" + names.front() + "'; expected 't_s'");
  std::vector<std::vector<double>> columns(names.size());
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (detail::trim(line).empty())
      continue;
    const auto fields = detail::split_commas(line);
    if (fields.size() != names.size())
      throw std::runtime_error(name + ":" + std::to_string(line_no) + ": " +
                               std::to_string(fields.size()) + " fields; the header has " +
                               std::to_string(names.size()));
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const auto text = detail::trim(fields[c]);
      double value = 0.0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(value))
        throw std::runtime_error(name + ":" + std::to_string(line_no) + ": column '" + names[c] +
                                 "': '" + std::string(text) + "' is not a finite number");
      columns[c].push_back(value);
    }
    const auto& t = columns.front();
    if (t.size() > 1 && t[t.size() - 1] < t[t.size() - 2])
      throw std::runtime_error(name + ":" + std::to_string(line_no) + ": t_s goes back in time");
  }
  if (columns.front().empty())
    throw std::runtime_error(name + ": no data rows after the header");
  return Table(std::move(names), std::move(columns));
}

/// Reads a telemetry file (see parse()).
inline Table read(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(path + ": cannot open telemetry file");
  return parse(in, path);
}

/// Median time step [s] of a column of times (0 for fewer than two rows).
inline double median_step(const std::vector<double>& t) {
  if (t.size() < 2)
    return 0.0;
  std::vector<double> steps;
  steps.reserve(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i)
    steps.push_back(t[i] - t[i - 1]);
  std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2),
                   steps.end());
  return steps[steps.size() / 2];
}

}  // namespace kr210::telemetry
