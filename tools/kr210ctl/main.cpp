// kr210ctl: the command line of the KR210 controller. Subcommands register themselves.
#include "command.hpp"
#include "kr210/control/controller.hpp"

#include <cstdio>
#include <exception>
#include <map>

namespace kr210::cli {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}
}  // namespace kr210::cli

int main(int argc, char** argv) {
  using namespace kr210::cli;
  CLI::App app{"kr210ctl: real-time pick-and-place controller for the KUKA KR210"};
  app.require_subcommand(1);
  std::map<CLI::App*, Runner> runners;
  for (auto& command : registry()) {
    CLI::App* sub = app.add_subcommand(command.name, command.description);
    runners[sub] = command.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message and the usage
    return kExitUsage;
  }
  try {
    for (auto& [sub, run] : runners) {
      if (sub->parsed()) {
        return run();
      }
    }
  } catch (const UsageError& e) {
    std::fprintf(stderr, "kr210ctl: %s\n", e.what());
    return kExitUsage;
  } catch (const kr210::control::HardwareError& e) {
    // The drives failed set-up or teardown (refused enable, a drive in fault, no SDO answer):
    // the command ran and failed.
    std::fprintf(stderr, "kr210ctl: error: %s\n", e.what());
    return kExitFailure;
  } catch (const std::exception& e) {
    // Configuration and set-up errors carry a message a user can act on; no stack trace.
    std::fprintf(stderr, "kr210ctl: error: %s\n", e.what());
    return kExitUsage;
  }
  return kExitUsage;
}
