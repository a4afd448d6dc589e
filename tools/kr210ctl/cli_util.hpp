#pragma once
/// Helpers shared by kr210ctl subcommands: numbers and joint values from the command line (with
/// the unit checks that name a likely mistake), the config file options, JSON output through
/// nlohmann-json, and the short statistics summary. Command-line code only (allocates, throws
/// UsageError).

#include "command.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/control/stats.hpp"
#include "kr210/kinematics/model.hpp"
#include "numbers.hpp"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

namespace kr210::cli {

/// Keys print in the order they are added (the documented order), not sorted.
using Json = nlohmann::ordered_json;

/// Adds a required positional option of exactly `count` numbers, each through `validator`
/// (default: joint_value). CLI11 rejects fewer, more, or a bad number with a usage message
/// naming the option (exit status kExitUsage).
inline CLI::Option* add_numbers(CLI::App& app, const std::string& name, std::vector<double>& out,
                                int count, const std::string& description,
                                const CLI::Validator& validator = joint_value()) {
  return app.add_option(name, out, description)->expected(count)->required()->check(validator);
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

/// `--speed PCT`, the speed override in percent (see speed_percent).
inline CLI::Option* add_speed(CLI::App& app, double& percent) {
  return app.add_option("--speed", percent, "speed override [%], 1 to 100 (a pendant's range)")
      ->check(speed_percent())
      ->capture_default_str();
}

/// Numbers [rad, or deg with `degrees`] as radians; non-finite values are a UsageError naming
/// `what` (the validators already refuse them; this guards callers that build values).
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

/// Whether an angle given in radians is more likely degrees: beyond a full turn (no radian value
/// a user types for an arm joint or a pose angle is), and within `lo`..`hi` when read as degrees.
/// A value such as -1.57 is a plain radian value, however close to 0 it would be in degrees.
inline bool looks_like_degrees(double value_rad, double lo_rad, double hi_rad) {
  const double as_rad = kinematics::deg_to_rad(value_rad);
  return std::abs(value_rad) > 2.0 * std::numbers::pi && as_rad >= lo_rad && as_rad <= hi_rad;
}

/// The first joint of `q` outside the robot's limits, as "--joints: joint 1 = 30 rad is outside
/// its limits [-3.2289, 3.2289] rad", with "; joint values are radians, and this looks like
/// degrees: add --deg" when looks_like_degrees, else how far beyond the limit it is. Empty when
/// every joint is within limits.
inline std::string joint_limit_problem(const kinematics::RobotModel& model,
                                       const kinematics::JointVector& q, bool degrees,
                                       const std::string& what) {
  const auto& lim = model.limits;
  for (int i = 0; i < kinematics::kNumJoints; ++i) {
    if (q[i] >= lim.lower_rad[i] && q[i] <= lim.upper_rad[i]) {
      continue;
    }
    char buffer[320];
    if (degrees) {
      std::snprintf(buffer, sizeof buffer,
                    "%s: joint %d = %.6g deg is outside its limits [%.4f, %.4f] deg", what.c_str(),
                    i + 1, kinematics::rad_to_deg(q[i]), kinematics::rad_to_deg(lim.lower_rad[i]),
                    kinematics::rad_to_deg(lim.upper_rad[i]));
      return buffer;
    }
    std::snprintf(buffer, sizeof buffer,
                  "%s: joint %d = %.6g rad is outside its limits [%.4f, %.4f] rad", what.c_str(),
                  i + 1, q[i], lim.lower_rad[i], lim.upper_rad[i]);
    std::string message = buffer;
    if (looks_like_degrees(q[i], lim.lower_rad[i], lim.upper_rad[i])) {
      message += "; joint values are radians, and this looks like degrees: add --deg";
    } else {
      const bool below = q[i] < lim.lower_rad[i];
      std::snprintf(buffer, sizeof buffer, " (%.4g rad %s its %s limit)",
                    below ? lim.lower_rad[i] - q[i] : q[i] - lim.upper_rad[i],
                    below ? "below" : "above", below ? "lower" : "upper");
      message += buffer;
    }
    return message;
  }
  return {};
}

/// Throws UsageError (exit 2) for a joint outside its limits (see joint_limit_problem).
inline void check_joint_limits(const kinematics::RobotModel& model,
                               const kinematics::JointVector& q, bool degrees,
                               const std::string& what) {
  const std::string problem = joint_limit_problem(model, q, degrees, what);
  if (!problem.empty()) {
    throw UsageError(problem);
  }
}

/// No arm reaches this far [m]: a position beyond it is a unit mistake, not an unreachable pose.
inline constexpr double kImplausibleDistanceM = 100.0;

/// Throws UsageError for a position [m] further than kImplausibleDistanceM from the base, and
/// says when it looks like millimetres.
inline void check_position(const Eigen::Vector3d& p, const std::string& what) {
  const double distance = p.norm();
  if (!(distance <= kImplausibleDistanceM)) {
    char buffer[320];
    std::snprintf(buffer, sizeof buffer,
                  "%s (%g, %g, %g) is %.4g m from the robot base, far beyond any arm's reach "
                  "(the KR210's is about 3 m); positions are in metres",
                  what.c_str(), p.x(), p.y(), p.z(), distance);
    std::string message = buffer;
    if (distance / 1000.0 <= 10.0) {
      std::snprintf(buffer, sizeof buffer,
                    ": this looks like millimetres, in metres it is %g %g %g", p.x() / 1000.0,
                    p.y() / 1000.0, p.z() / 1000.0);
      message += buffer;
    }
    throw UsageError(message);
  }
}

/// Throws UsageError naming `option` if `path` cannot be opened for writing (checked before any
/// backend is brought up, so a typo costs nothing). Creates the file if it does not exist.
inline void check_writable(const std::string& path, const std::string& option) {
  std::FILE* f = std::fopen(path.c_str(), "a");
  if (f == nullptr) {
    throw UsageError(option + " " + path + ": cannot open for writing: " + std::strerror(errno));
  }
  std::fclose(f);
}

/// `value` with rounding noise below 1e-12 shown as 0 (no "-0.000000" in tables).
inline double tidy(double value) {
  return std::abs(value) < 1e-12 ? 0.0 : value;
}

/// Old hand-written JSON pieces, kept for commands not yet on nlohmann-json (cmd_telemetry.cpp,
/// owned elsewhere). New code builds a Json value and prints it with print_json.
inline std::string json_number(double value) {
  if (!std::isfinite(value)) {
    return "null";
  }
  return value == 0.0 ? std::string("0") : Json(value).dump();
}
inline const char* json_bool(bool value) {
  return value ? "true" : "false";
}

/// A JSON array of any Eigen vector or container of doubles (non-finite values become null).
template <typename Vector>
Json json_array(const Vector& values) {
  Json out = Json::array();
  for (int i = 0; i < static_cast<int>(values.size()); ++i) {
    out.push_back(values[i]);
  }
  return out;
}

/// Prints `value` as one line of JSON on stdout (invalid UTF-8 in strings, e.g. from a path,
/// is replaced rather than thrown on).
inline void print_json(const Json& value) {
  const std::string text = value.dump(-1, ' ', false, Json::error_handler_t::replace);
  std::fwrite(text.data(), 1, text.size(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

/// The statistics as JSON, the keys of StatsReport::to_json (a contract).
inline Json stats_json(const control::StatsReport& s) {
  const auto summary = [](const control::LatencySummary& l) {
    return Json{{"min", l.min_us},   {"p50", l.p50_us}, {"p99", l.p99_us},
                {"p999", l.p999_us}, {"max", l.max_us}, {"mean", l.mean_us}};
  };
  Json out{{"cycles", s.cycles},
           {"overruns", s.overruns},
           {"wakeup_latency_us", summary(s.wakeup)},
           {"compute_us", summary(s.compute)},
           {"skipped_periods", s.skipped_periods},
           {"max_consecutive_overruns", s.max_consecutive_overruns},
           {"telemetry_dropped", s.telemetry_dropped},
           {"events_dropped", s.events_dropped},
           {"period_us", s.period_us},
           {"mean_period_us", s.mean_period_us}};
  if (s.paced) {  // the backend clocked the loop (rsi): the cycle as the robot sees it
    out["paced"] = true;
    out["interval_us"] = summary(s.interval);
    out["receive_to_send_us"] = summary(s.receive_to_send);
  }
  return out;
}

/// Three lines: counters, and min/p50/p99/max of wake-up latency and compute time (the full table
/// with histograms is StatsReport::to_text).
inline std::string stats_summary(const control::StatsReport& s) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer,
                "cycles %llu, overruns %llu (max %llu in a row), skipped periods %llu, telemetry "
                "dropped %llu\n"
                "wake-up latency [us]: min %.1f  p50 %.1f  p99 %.1f  max %.1f\n"
                "compute [us]:         min %.1f  p50 %.1f  p99 %.1f  max %.1f\n",
                static_cast<unsigned long long>(s.cycles),
                static_cast<unsigned long long>(s.overruns),
                static_cast<unsigned long long>(s.max_consecutive_overruns),
                static_cast<unsigned long long>(s.skipped_periods),
                static_cast<unsigned long long>(s.telemetry_dropped), s.wakeup.min_us,
                s.wakeup.p50_us, s.wakeup.p99_us, s.wakeup.max_us, s.compute.min_us,
                s.compute.p50_us, s.compute.p99_us, s.compute.max_us);
  std::string out = buffer;
  if (s.paced) {
    std::snprintf(buffer, sizeof buffer,
                  "cycle interval [us]:  min %.1f  p50 %.1f  p99 %.1f  max %.1f\n"
                  "receive to send [us]: min %.1f  p50 %.1f  p99 %.1f  max %.1f\n",
                  s.interval.min_us, s.interval.p50_us, s.interval.p99_us, s.interval.max_us,
                  s.receive_to_send.min_us, s.receive_to_send.p50_us, s.receive_to_send.p99_us,
                  s.receive_to_send.max_us);
    out += buffer;
  }
  return out;
}

}  // namespace kr210::cli
