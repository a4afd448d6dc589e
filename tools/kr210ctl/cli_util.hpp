#pragma once
/// Helpers shared by kr210ctl subcommands: six joint values from the command line, the robot
/// file option, and JSON output. Command-line code only (allocates, throws UsageError).

#include "command.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/kinematics/model.hpp"

#include <charconv>
#include <cmath>
#include <string>
#include <vector>

namespace kr210::cli {

/// Adds a required positional option of exactly `count` numbers; CLI11 rejects fewer, more, or a
/// word where a number belongs with a usage message (exit status kExitUsage).
inline CLI::Option* add_numbers(CLI::App& app, const std::string& name, std::vector<double>& out,
                                int count, const std::string& description) {
  return app.add_option(name, out, description)->expected(count)->required();
}

/// Adds `--config FILE` (the robot file, default config/kr210.yaml).
inline CLI::Option* add_robot_config(CLI::App& app, std::string& path) {
  path = config::default_robot_path();
  return app.add_option("--config", path, "robot file")->capture_default_str();
}

/// --can-config FILE: the drive bus file of --backend can. Left empty, the backend takes
/// $KR210_CAN_CONFIG, else config/can.yaml.
inline CLI::Option* add_can_config(CLI::App& app, std::string& path) {
  return app.add_option("--can-config", path,
                        "bus file for --backend can (default: $KR210_CAN_CONFIG, else "
                        "config/can.yaml)");
}

/// Numbers [rad, or deg with `degrees`] as radians; non-finite values are a UsageError naming
/// `what`.
inline std::vector<double> radians_from(const std::vector<double>& values, bool degrees,
                                        const std::string& what) {
  std::vector<double> out;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      throw UsageError(what + " value " + std::to_string(i + 1) + " is not a finite number");
    }
    out.push_back(degrees ? kinematics::deg_to_rad(values[i]) : values[i]);
  }
  return out;
}

/// Six values as a joint vector [rad] (see radians_from).
inline kinematics::JointVector joints_from(const std::vector<double>& values, bool degrees,
                                           const std::string& what) {
  if (values.size() != static_cast<std::size_t>(kinematics::kNumJoints)) {
    throw UsageError(what + " needs " + std::to_string(kinematics::kNumJoints) + " values, got " +
                     std::to_string(values.size()));
  }
  const std::vector<double> rad = radians_from(values, degrees, what);
  kinematics::JointVector q;
  for (int i = 0; i < kinematics::kNumJoints; ++i) {
    q[i] = rad[static_cast<std::size_t>(i)];
  }
  return q;
}

/// A JSON number in the shortest form that reads back to the same double; null if not finite
/// (JSON has no NaN).
inline std::string json_number(double value) {
  if (!std::isfinite(value)) {
    return "null";
  }
  if (value == 0.0) {
    return "0";  // also for -0
  }
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

/// `value` with rounding noise below 1e-12 shown as 0 (no "-0.000000" in tables).
inline double tidy(double value) {
  return std::abs(value) < 1e-12 ? 0.0 : value;
}

inline const char* json_bool(bool value) {
  return value ? "true" : "false";
}

/// "[a,b,...]" of any Eigen vector or container of doubles.
template <typename Vector>
std::string json_array(const Vector& values) {
  std::string out = "[";
  for (int i = 0; i < static_cast<int>(values.size()); ++i) {
    out += (i == 0 ? "" : ",") + json_number(values[i]);
  }
  return out + "]";
}

}  // namespace kr210::cli
