#pragma once
/// The `kr210ctl drives` command family (commissioning of the CiA 402 drives on the bus).
///
/// cmd_drives.cpp owns the `drives` command and its read-only subcommands (`scan`, `status`);
/// other files (cmd_drives_actions.cpp: `enable`, `disable`, `reset-fault`, `home`) add
/// subcommands with a file-scope DrivesRegistrar, as the top-level commands do with Registrar:
///
///   const DrivesRegistrar reg{"enable", "enable every configured drive",
///       [](CLI::App& app, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
///         app.add_option("--joint", ...);
///         return [opt] { return run_enable(*opt); };
///       }};
///
/// Every subcommand gets the shared options (--can-config, --interface, --json, --timeout-ms,
/// --listen-ms)
/// filled into its own DrivesOptions; add_drives_options() is called for it before its setup.
/// Exit statuses as every command: 0 ok, 1 the command ran and failed (no answer, a drive in
/// fault, ...), 2 bad input or configuration. With --json only JSON goes to stdout.
/// Command-line code: allocates and throws.
///
/// Note for kr210ctl's unity build: names at file scope (also in anonymous namespaces) of two
/// cmd_*.cpp files may meet in one translation unit; give them file-specific names.

#include "command.hpp"
#include "kr210/config/can.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace kr210::cli {

/// Options every `drives` subcommand takes.
struct DrivesOptions {
  std::string can_config;  ///< --can-config (empty: $KR210_CAN_CONFIG, else config/can.yaml)
  std::string interface;   ///< --interface (empty: the one in the bus file)
  bool json = false;       ///< --json
  int timeout_ms = 0;      ///< --timeout-ms: per SDO request (0: the bus file's sdo_timeout_ms)
  /// --listen-ms: how long to take in heartbeats, boot-ups and EMCYs before asking (0: twice the
  /// bus file's heartbeat period + 50 ms, at least 200 ms).
  int listen_ms = 0;
};

using DrivesSetup =
    std::function<Runner(CLI::App& subcommand, const std::shared_ptr<DrivesOptions>& options)>;

struct DrivesSubcommand {
  std::string name;
  std::string description;
  DrivesSetup setup;
};

/// All `drives` subcommands, in registration order (static-initialisation safe).
std::vector<DrivesSubcommand>& drives_registry();

/// Registers one `drives` subcommand at static-initialisation time.
struct DrivesRegistrar {
  DrivesRegistrar(std::string name, std::string description, DrivesSetup setup) {
    drives_registry().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

/// Adds the shared options to a subcommand (done for every registered one).
void add_drives_options(CLI::App& app, DrivesOptions& options);

/// The bus file of the options (--can-config, else $KR210_CAN_CONFIG, else config/can.yaml),
/// loaded, with --interface and --timeout-ms applied. Throws config::ConfigError (exit 2).
[[nodiscard]] config::CanConfig load_drives_config(const DrivesOptions& options);

}  // namespace kr210::cli
