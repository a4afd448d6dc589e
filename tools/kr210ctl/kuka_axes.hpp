#pragma once
// KUKA axis angles on the command line (--kuka): A1..A6 in degrees, as the smartPAD shows them,
// mapped to the model's joints by config/rsi.yaml's kuka_axes ($KR210_RSI_CONFIG if set;
// docs/rsi.md "KUKA's axis convention").
#include "command.hpp"
#include "kr210/config/rsi.hpp"
#include "kr210/rsi_backend/axes.hpp"

#include <cstdlib>
#include <string>
#include <vector>

namespace kr210::cli {

inline config::KukaAxisMap kuka_axis_map() {
  const char* env = std::getenv("KR210_RSI_CONFIG");
  const std::string path =
      env != nullptr && *env != '\0' ? std::string(env) : config::default_rsi_config_path();
  return config::load_rsi_config(path).axes;
}

/// Six KUKA angles [deg] as model joints [rad]; UsageError unless six finite values.
inline kinematics::JointVector joints_from_kuka(const std::vector<double>& values,
                                                const std::string& what) {
  if (values.size() != 6) {
    throw UsageError(what + " --kuka needs six KUKA angles A1..A6 [deg], got " +
                     std::to_string(values.size()));
  }
  rsi::Axes a{};
  for (std::size_t i = 0; i < 6; ++i) {
    a[i] = values[i];
  }
  return rsi::kuka_to_joints(kuka_axis_map(), a);
}

/// Model joints [rad] as KUKA angles A1..A6 [deg].
inline std::vector<double> kuka_from_joints(const kinematics::JointVector& q) {
  const rsi::Axes a = rsi::joints_to_kuka(kuka_axis_map(), q);
  return {a.begin(), a.end()};
}

}  // namespace kr210::cli
