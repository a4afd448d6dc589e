#pragma once
/// A program the test starts as a child process (kr210ctl, kr210-drives, ...), with its stdout and
/// stderr in files, killed with SIGKILL if still running when the object goes.
///
///   kr210::testing::ChildProcess drives({KR210_DRIVES_EXE, "--nodes", "1-6"}, dir + "/d.out",
///                                       dir + "/d.err");
///   drives.signal(SIGTERM);
///   EXPECT_EQ(drives.wait(5s), 0);

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <sys/types.h>

namespace kr210::testing {

/// The whole text of a file ("" if it cannot be read).
[[nodiscard]] std::string slurp(const std::string& path);

class ChildProcess {
 public:
  using Clock = std::chrono::steady_clock;

  /// Starts argv[0] (a path) with this process's environment, less every variable whose
  /// "NAME=value" starts with one of `drop_env`, plus the "NAME=value" strings of `extra_env`.
  /// stdin is /dev/null. Throws std::runtime_error if the program cannot be started.
  ChildProcess(const std::vector<std::string>& argv, const std::string& out_path,
               const std::string& err_path, const std::vector<std::string>& extra_env = {},
               const std::vector<std::string>& drop_env = {});
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void signal(int signal_number) const;
  /// Exit status (128 + N for signal N), or nullopt if it did not end within `timeout`.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  /// False once the process has ended (its status is then kept for wait()).
  [[nodiscard]] bool running();
  /// When wait() or running() first saw the process ended.
  [[nodiscard]] Clock::time_point ended() const { return ended_; }
  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] std::string out() const { return slurp(out_path_); }
  [[nodiscard]] std::string err() const { return slurp(err_path_); }

 private:
  bool reap();

  pid_t pid_ = -1;
  std::optional<int> status_;
  Clock::time_point ended_{};
  std::string out_path_;
  std::string err_path_;
};

}  // namespace kr210::testing
