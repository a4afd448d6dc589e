#pragma once
/// A telemetry CSV named on the command line (plot, view): a file that cannot be read or breaks
/// the column contract is bad input, exit 2 (main maps UsageError to it). `kr210ctl telemetry`
/// is the checker itself and reports such a file as a failed check instead.

#include "../plot/telemetry_csv.hpp"
#include "command.hpp"

#include <stdexcept>
#include <string>

namespace kr210::cli {

inline telemetry::Table read_telemetry_input(const std::string& path) {
  try {
    return telemetry::read(path);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
}

}  // namespace kr210::cli
