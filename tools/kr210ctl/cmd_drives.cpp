// kr210ctl drives SUBCOMMAND: commissioning of the CiA 402 drives (see drives.hpp).
//
//   kr210ctl drives scan   [--json]   which node ids 1..127 answer, with their identity
//   kr210ctl drives status [--json]   per configured node: NMT, CiA 402 state, errors
//
// Subcommands of other files (cmd_drives_actions.cpp) register through DrivesRegistrar.
#include "cli_util.hpp"
#include "drives.hpp"

#include <cstdlib>
#include <memory>
#include <string>

namespace kr210::cli {

std::vector<DrivesSubcommand>& drives_registry() {
  static std::vector<DrivesSubcommand> subcommands;
  return subcommands;
}

void add_drives_options(CLI::App& app, DrivesOptions& options) {
  add_can_config(app, options.can_config);
  app.add_option("--interface", options.interface,
                 "CAN interface (default: the interface of the bus file)");
  app.add_flag("--json", options.json, "JSON on stdout (logs stay on stderr)");
  app.add_option("--timeout-ms", options.timeout_ms,
                 "SDO response timeout per request [ms] (default: the bus file's sdo_timeout_ms)")
      ->check(CLI::Range(1, 10000));
}

config::CanConfig load_drives_config(const DrivesOptions& options) {
  std::string path = options.can_config;
  if (path.empty()) {
    const char* env = std::getenv("KR210_CAN_CONFIG");
    path = env != nullptr && *env != '\0' ? env : config::default_can_config_path();
  }
  config::CanConfig cfg = config::load_can_config(path);
  if (!options.interface.empty()) {
    cfg.interface = options.interface;
  }
  if (options.timeout_ms > 0) {
    cfg.sdo_timeout_ms = options.timeout_ms;
  }
  return cfg;
}

namespace {

int run_drives_scan(const DrivesOptions& /*options*/) {
  throw std::runtime_error("drives scan: not implemented yet");
}

int run_drives_status(const DrivesOptions& /*options*/) {
  throw std::runtime_error("drives status: not implemented yet");
}

const DrivesRegistrar drives_scan_registrar{
    "scan", "list the node ids 1..127 that answer, with device type, name, versions and identity",
    [](CLI::App& /*app*/, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      return [opt] { return run_drives_scan(*opt); };
    }};

const DrivesRegistrar drives_status_registrar{
    "status",
    "per configured node: NMT state, CiA 402 state, mode, statusword bits, last EMCY, errors",
    [](CLI::App& /*app*/, const std::shared_ptr<DrivesOptions>& opt) -> Runner {
      return [opt] { return run_drives_status(*opt); };
    }};

const Registrar cmd_drives_registrar{
    "drives", "commission the CiA 402 drives: scan, status, and the actions of drives.hpp",
    [](CLI::App& app) -> Runner {
      app.require_subcommand(1);
      struct Chosen {
        CLI::App* app;
        std::shared_ptr<DrivesOptions> options;  // CLI11 writes into it while parsing
        Runner run;
      };
      auto chosen = std::make_shared<std::vector<Chosen>>();
      for (const DrivesSubcommand& s : drives_registry()) {
        CLI::App* sub = app.add_subcommand(s.name, s.description);
        auto options = std::make_shared<DrivesOptions>();
        add_drives_options(*sub, *options);
        chosen->push_back({sub, options, s.setup(*sub, options)});
      }
      return [chosen] {
        for (const Chosen& c : *chosen) {
          if (c.app->parsed()) {
            return c.run();
          }
        }
        return kExitUsage;
      };
    }};

}  // namespace
}  // namespace kr210::cli
