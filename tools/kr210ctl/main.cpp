// kr210ctl: the command line of the KR210 controller. Subcommands register themselves.
//
// Exit status (README, "The command line"): 0 success; 1 the command ran and failed (a refused
// plan, a fault, a grasp that failed, and also hardware or a machine that fails it: no
// SocketCAN, a drive that does not answer, a telemetry file that cannot be written to the end);
// 2 bad input: arguments (CLI11 parse and validation errors, UsageError) or a bad
// configuration file (config::ConfigError, std::invalid_argument from a loader).
// With --json, stdout carries JSON even then: {"error":"...","exit_status":N}. Every log line
// (spdlog, every command and backend) goes to stderr.
#include "command.hpp"
#include "kr210/config/yaml_reader.hpp"
#include "kr210/control/controller.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <yaml-cpp/exceptions.h>
#include <nlohmann/json.hpp>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#ifndef KR210_VERSION
#define KR210_VERSION "unknown"
#endif

namespace kr210::cli {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}

namespace {

bool json_requested(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--json") == 0) {
      return true;
    }
  }
  return false;
}

/// One prefix each: "kr210ctl: error: MESSAGE" on stderr, {"error": "MESSAGE"} in the JSON (whose
/// key already says it is an error).
int fail(int status, const std::string& message, bool json) {
  std::fprintf(stderr, "kr210ctl: error: %s\n", message.c_str());
  if (json) {
    const nlohmann::json out{{"error", message}, {"exit_status", status}};
    std::printf("%s\n", out.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
  }
  return status;
}

/// CLI11 reads "-inf" and "-nan" as the short option "-i" or "-n" and then counts one value too
/// few ("At least 6 required but received 5"); they are numbers, refused as "inf" and "nan" are,
/// and the message says so. "-.5" is a number CLI11 also takes for an option: it is passed on as
/// "-0.5", the same value. Returns the refused word, or empty.
std::string normalise_negative_numbers(std::vector<std::string>& args) {
  for (std::string& a : args) {
    if (a.size() < 2 || a[0] != '-' || a[1] == '-') {
      continue;
    }
    std::string rest = a.substr(1);
    for (char& c : rest) {
      c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
    if (rest == "inf" || rest == "infinity" || rest == "nan") {
      return a;
    }
    if (rest.size() >= 2 && rest[0] == '.' && std::isdigit(static_cast<unsigned char>(rest[1]))) {
      a.insert(1, "0");
    }
  }
  return {};
}

}  // namespace
}  // namespace kr210::cli

int main(int argc, char** argv) {
  using namespace kr210::cli;
  // stdout is for results (tables, CSV, JSON); spdlog's default logger writes to stdout, so
  // every logger made from the default (backends, controller) is sent to stderr instead.
  spdlog::set_default_logger(spdlog::stderr_color_mt("kr210ctl"));
  const bool json = json_requested(argc, argv);

  CLI::App app{"kr210ctl: real-time pick-and-place controller for the KUKA KR210"};
  app.set_version_flag("--version", std::string("kr210ctl ") + KR210_VERSION);
  app.require_subcommand(1);
  std::map<CLI::App*, Runner> runners;
  for (auto& command : registry()) {
    CLI::App* sub = app.add_subcommand(command.name, command.description);
    runners[sub] = command.setup(*sub);
  }
  std::vector<std::string> args(argv + 1, argv + argc);
  if (const std::string word = normalise_negative_numbers(args); !word.empty()) {
    return fail(kExitUsage,
                "'" + word +
                    "': not a number kr210ctl takes; every number is a finite decimal (no inf, "
                    "nan or hex)",
                json);
  }
  std::vector<char*> words{argv[0]};
  for (std::string& a : args) {
    words.push_back(a.data());
  }
  try {
    app.parse(static_cast<int>(words.size()), words.data());
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (json) {
      return fail(kExitUsage, e.what(), true);
    }
    app.exit(e);  // prints the message and the usage
    return kExitUsage;
  }
  try {
    for (auto& [sub, run] : runners) {
      if (sub->parsed()) {
        const int status = run();
        // A result that did not reach stdout (a full disk, /dev/full, a closed pipe) is a
        // failure, not a success with nothing printed.
        if (std::fflush(stdout) != 0 || std::ferror(stdout) != 0) {
          std::fprintf(stderr, "kr210ctl: error: cannot write the result to stdout: %s\n",
                       std::strerror(errno));
          return status == kExitOk ? kExitFailure : status;
        }
        return status;
      }
    }
  } catch (const UsageError& e) {
    return fail(kExitUsage, e.what(), json);
  } catch (const kr210::config::ConfigError& e) {
    return fail(kExitUsage, e.what(), json);
  } catch (const std::invalid_argument& e) {
    return fail(kExitUsage, e.what(), json);
  } catch (const kr210::control::HardwareError& e) {
    // The drives failed set-up or teardown (refused enable, a drive in fault, no SDO answer):
    // the command ran and failed.
    return fail(kExitFailure, e.what(), json);
  } catch (const std::exception& e) {
    // The input was good and the command ran: bringing up the backend or running it failed
    // (no SocketCAN, a drive that refuses, ...). A message a user can act on, no stack trace.
    return fail(kExitFailure, e.what(), json);
  }
  return kExitUsage;
}
