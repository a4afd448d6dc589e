#pragma once
/// Subcommand registry of the `kr210ctl` executable.
///
/// Each subcommand lives in its own `cmd_<name>.cpp` and registers itself with a file-scope
/// `Registrar`. Its setup function adds options to the CLI11 subcommand and returns the function
/// that runs it; that function returns the process exit status.
///
/// Exit statuses: 0 success, 1 the command ran and failed (unreachable pose, fault, ...),
/// 2 bad arguments or bad configuration (a usage or validation message was printed).

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace kr210::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

using Runner = std::function<int()>;
using Setup = std::function<Runner(CLI::App& subcommand)>;

struct Command {
  std::string name;
  std::string description;
  Setup setup;
};

/// All registered subcommands, in registration order (static-initialisation safe).
std::vector<Command>& registry();

/// Registers one subcommand at static-initialisation time.
struct Registrar {
  Registrar(std::string name, std::string description, Setup setup) {
    registry().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

/// Thrown by a runner for a usage error found after parsing (e.g. a bad value combination);
/// main prints the message and exits with kExitUsage.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace kr210::cli
