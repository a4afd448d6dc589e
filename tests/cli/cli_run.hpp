#pragma once
// Runs the built kr210ctl (KR210_BINARY_DIR/tools/kr210ctl) with stdout and stderr kept apart,
// and parses stdout as JSON the way a script would.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace kr210::cli_test {

struct Output {
  int status = -1;
  std::string out;  ///< stdout only
  std::string err;  ///< stderr only
};

inline std::string kr210ctl() {
  return std::string(KR210_BINARY_DIR) + "/tools/kr210ctl";
}

/// A fresh empty directory under the build tree, removed by the caller when wanted.
inline std::filesystem::path scratch_dir(const std::string& name) {
  const auto dir = std::filesystem::path(KR210_BINARY_DIR) / "tests" / "cli" / "scratch" /
                   (name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// Runs `prefix kr210ctl arguments` through /bin/sh (arguments are shell words; quote them).
/// Reads at most `max_out` bytes of stdout: a command that prints without end then dies of
/// SIGPIPE (status -1) instead of filling the test's memory.
inline Output run_split(const std::string& arguments, const std::string& prefix = "",
                        std::size_t max_out = 16u << 20) {
  static int counter = 0;
  const auto err_path =
      std::filesystem::temp_directory_path() /
      ("kr210ctl-cli-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".err");
  const std::string command =
      prefix + kr210ctl() + " " + arguments + " 2>'" + err_path.string() + "'";
  Output result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) {
    return result;
  }
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while (result.out.size() < max_out &&
         (n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.out.append(buffer.data(), n);
  }
  const int raw = pclose(pipe);
  result.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::ifstream err(err_path);
  std::stringstream text;
  text << err.rdbuf();
  result.err = text.str();
  std::filesystem::remove(err_path);
  return result;
}

/// stdout parsed as one JSON document; a parse failure fails the test and returns null.
inline nlohmann::json parse_json(const Output& r) {
  try {
    return nlohmann::json::parse(r.out);
  } catch (const nlohmann::json::exception& e) {
    ADD_FAILURE() << "stdout is not one JSON document (" << e.what() << "):\n"
                  << r.out << "\nstderr:\n"
                  << r.err;
    return nullptr;
  }
}

/// Data rows (header excluded) of a telemetry CSV.
inline long csv_rows(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  long rows = -1;
  while (std::getline(in, line)) {
    ++rows;
  }
  return rows;
}

/// Whether `text` has `part` in it.
inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace kr210::cli_test
