// The crash stop of the control library (kr210/control/fail_safe.hpp), each case in a forked
// child that does what a controller main does, the parent reading what the child's backend did:
// a stack overflow on the control thread, on the main thread and on another thread runs the
// handler (alternate signal stacks) and every armed backend's emergency_stop(); a Controller
// arms its backend by itself, also in a program that installed nothing; SIGHUP is a stop request
// and SIGPIPE does not end the process.
#include "kr210/control/fail_safe.hpp"
#include "kr210/control/controller.hpp"
#include "kr210/control/rt_setup.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <string>
#include <thread>

#if defined(__SANITIZE_ADDRESS__)
#define KR210_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define KR210_ASAN 1
#endif
#endif

namespace kr210::control {
namespace {
namespace fail_safe_test {  // this file's helpers (the tests build as one unity source)

// A deep recursion until the stack ends (volatile frames: not optimised into a loop).
[[gnu::noinline]] int overflow(int depth) {
  if (depth < 0) {
    return 0;  // never: keeps the compiler from calling the recursion infinite
  }
  volatile char frame[4096];
  frame[0] = static_cast<char>(depth);
  return overflow(depth + 1) + frame[0];
}

// A backend with no drives that reports to `fd`: 'E' when emergency_stop() runs, 'W' for a write
// that would still have sent after it (it must not: the halt comes first).
class ReportingHardware final : public hal::HardwareInterface {
 public:
  explicit ReportingHardware(int fd) : fd_(fd) {}
  const char* name() const noexcept override { return "reporting"; }
  hal::Status configure() override { return hal::Status::success(); }
  hal::Status activate() override {
    command_ = hal::JointCommand{};
    state_ = hal::JointState{};
    return hal::Status::success();
  }
  hal::Status deactivate() override { return hal::Status::success(); }
  hal::Status shutdown() override { return hal::Status::success(); }
  hal::ReturnType read(hal::Duration time, hal::Duration) noexcept override {
    state_.position_rad = command_.position_rad;
    state_.stamp = time;
    return hal::ReturnType::ok;
  }
  hal::ReturnType write(hal::Duration, hal::Duration) noexcept override {
    if (cycle_halted()) {
      return hal::ReturnType::error;  // honours the latch: sends nothing
    }
    if (overflow_after_.load() > 0 && ++writes_ >= overflow_after_.load()) {
      (void)overflow(0);
    }
    if (stopped_.load()) {
      report('W');  // sent after the crash stop: the latch failed
    }
    return hal::ReturnType::ok;
  }
  bool emergency_stop() noexcept override {
    (void)HardwareInterface::emergency_stop();  // the halt
    stopped_.store(true);
    report('E');
    return true;
  }
  /// The control thread overflows its stack in write() after `writes` cycles.
  void overflow_in_write_after(int writes) noexcept { overflow_after_.store(writes); }

 private:
  void report(char c) noexcept { (void)::write(fd_, &c, 1); }
  int fd_;
  std::atomic<int> overflow_after_{0};
  std::atomic<bool> stopped_{false};
  int writes_ = 0;
};

struct Outcome {
  std::string reported;  // what the backend wrote to the pipe
  std::string err;       // the child's stderr
  bool exited = false;
  int code = -1;
  int signal = 0;
};

std::string drain(int fd) {
  std::string text;
  char buffer[512];
  ssize_t n = 0;
  while ((n = ::read(fd, buffer, sizeof buffer)) > 0) {
    text.append(buffer, static_cast<std::size_t>(n));
  }
  return text;
}

// Runs `body(report_fd)` in a forked child (its stderr captured) and collects the outcome.
template <typename Body>
Outcome in_child(Body&& body) {
  int report[2];
  int err[2];
  EXPECT_EQ(pipe(report), 0);
  EXPECT_EQ(pipe(err), 0);
  const pid_t child = fork();
  EXPECT_GE(child, 0);
  if (child == 0) {
    close(report[0]);
    close(err[0]);
    dup2(err[1], STDERR_FILENO);
    const int code = body(report[1]);
    _exit(code);
  }
  close(report[1]);
  close(err[1]);
  Outcome out;
  out.reported = drain(report[0]);
  out.err = drain(err[0]);
  close(report[0]);
  close(err[0]);
  int status = 0;
  EXPECT_EQ(waitpid(child, &status, 0), child);
  out.exited = WIFEXITED(status);
  out.code = out.exited ? WEXITSTATUS(status) : -1;
  out.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return out;
}

config::ControllerConfig loop_config() {
  config::ControllerConfig cfg;
  cfg.backend = "reporting";
  cfg.rate_hz = 500.0;
  cfg.realtime.lock_memory = false;
  cfg.realtime.fifo_priority = 0;
  cfg.realtime.prefault_stack_bytes = 0;
  cfg.overrun.max_consecutive = 1'000'000;
  return cfg;
}

config::RobotConfig robot_config() {
  config::RobotConfig robot;
  robot.model = kinematics::kr210_defaults();
  return robot;
}

void expect_crash_stop(const Outcome& out, const char* signal_text) {
  EXPECT_TRUE(out.exited) << "killed by signal " << out.signal << "; stderr: " << out.err;
  EXPECT_EQ(out.code, 1) << out.err;
  EXPECT_EQ(out.reported, "E") << "the backend's emergency_stop() ran once, nothing sent after";
  EXPECT_NE(out.err.find(std::string("fatal: ") + signal_text), std::string::npos) << out.err;
  EXPECT_NE(out.err.find("drives sent quick stop"), std::string::npos) << out.err;
}

}  // namespace fail_safe_test
using namespace fail_safe_test;

TEST(FailSafe, StackOverflowOnTheControlThreadRunsTheCrashStop) {
#ifdef KR210_ASAN
  GTEST_SKIP() << "AddressSanitizer owns SIGSEGV";
#endif
  const Outcome out = in_child([](int fd) {
    install_fail_safe();
    const config::RobotConfig robot = robot_config();
    const config::ControllerConfig cfg = loop_config();
    ReportingHardware hw(fd);
    hw.overflow_in_write_after(50);
    Controller controller(robot, cfg, hw);
    controller.configure();
    controller.activate();
    controller.start_realtime();
    std::this_thread::sleep_for(std::chrono::seconds(10));  // the crash ends the process first
    return 7;
  });
  expect_crash_stop(out, "SIGSEGV");
}

TEST(FailSafe, StackOverflowOnTheMainThreadStopsTheRunningLoopsBackend) {
#ifdef KR210_ASAN
  GTEST_SKIP() << "AddressSanitizer owns SIGSEGV";
#endif
  const Outcome out = in_child([](int fd) {
    install_fail_safe();
    const config::RobotConfig robot = robot_config();
    const config::ControllerConfig cfg = loop_config();
    ReportingHardware hw(fd);
    Controller controller(robot, cfg, hw);
    controller.configure();
    controller.activate();
    controller.start_realtime();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return overflow(0);  // as a parser fed a body nested 700 deep would
  });
  expect_crash_stop(out, "SIGSEGV");
}

TEST(FailSafe, StackOverflowOnAThreadWithItsOwnSignalStack) {
#ifdef KR210_ASAN
  GTEST_SKIP() << "AddressSanitizer owns SIGSEGV";
#endif
  const Outcome out = in_child([](int fd) {
    install_fail_safe();
    ReportingHardware hw(fd);
    if (!arm_crash_stop(hw)) {
      return 3;
    }
    std::thread worker([] {
      install_signal_stack();  // a request thread of a server
      (void)overflow(0);
    });
    worker.join();
    return 4;
  });
  expect_crash_stop(out, "SIGSEGV");
}

TEST(FailSafe, AControllerArmsItsBackendInAProgramThatInstalledNothing) {
  const Outcome out = in_child([](int fd) -> int {
    const config::RobotConfig robot = robot_config();
    const config::ControllerConfig cfg = loop_config();
    ReportingHardware hw(fd);
    Controller controller(robot, cfg, hw);
    controller.configure();
    controller.activate();  // installs the crash handlers: SIGABRT was at its default
    controller.start_realtime();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::abort();
  });
  expect_crash_stop(out, "SIGABRT");
}

TEST(FailSafe, ADisarmedBackendIsLeftAloneAndAHaltedOneIsNotActivatedAgain) {
  const Outcome out = in_child([](int fd) {
    install_fail_safe();
    const config::RobotConfig robot = robot_config();
    const config::ControllerConfig cfg = loop_config();
    ReportingHardware hw(fd);
    {
      Controller controller(robot, cfg, hw);
      controller.configure();
      controller.activate();
      controller.shutdown();  // disarms
    }
    (void)hw.emergency_stop();  // as the handler would; reports 'E' once
    Controller again(robot, cfg, hw);
    again.configure();
    try {
      again.activate();
      return 5;  // a halted backend must not come back
    } catch (const HardwareError&) {
    }
    std::raise(SIGSEGV);  // nothing armed: the handler stops nothing
    return 6;
  });
  EXPECT_TRUE(out.exited) << out.err;
  EXPECT_EQ(out.code, 1) << out.err;
  EXPECT_EQ(out.reported, "E");
  EXPECT_NE(out.err.find("fatal: SIGSEGV (a crash in the controller); exit 1"), std::string::npos)
      << out.err;
}

TEST(FailSafe, SighupIsAStopRequestAndSigpipeDoesNotEndTheProcess) {
  const Outcome out = in_child([](int fd) {
    install_fail_safe();
    int p[2];
    if (pipe(p) != 0) {
      return 2;
    }
    close(p[0]);  // the reader is gone, as `| head -1` after its line
    const char c = 'x';
    if (::write(p[1], &c, 1) != -1 || errno != EPIPE) {
      return 3;
    }
    std::raise(SIGPIPE);
    std::raise(SIGHUP);
    if (stop_signal_received() != SIGHUP) {
      return 4;
    }
    (void)::write(fd, "H", 1);
    return 0;
  });
  EXPECT_TRUE(out.exited) << "killed by signal " << out.signal;
  EXPECT_EQ(out.code, 0);
  EXPECT_EQ(out.reported, "H");
}

}  // namespace
}  // namespace kr210::control
