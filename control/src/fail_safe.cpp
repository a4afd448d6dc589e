// The crash stop and the process's signals (see fail_safe.hpp). Everything a handler runs is
// async-signal-safe: lock-free atomics, write(2), the backends' emergency_stop(), _exit.
#include "kr210/control/fail_safe.hpp"

#include "kr210/control/rt_setup.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstddef>
#include <cstring>
#include <memory>

namespace kr210::control {
namespace {

std::array<std::atomic<hal::HardwareInterface*>, kMaxArmed> g_armed{};
std::atomic<bool> g_crashing{false};

constexpr int kCrashSignals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT};

void write_text(const char* text) noexcept {
  std::size_t left = std::strlen(text);
  while (left > 0) {
    const ssize_t n = ::write(STDERR_FILENO, text, left);
    if (n <= 0) {
      return;  // stderr closed or broken: the stop matters, the line does not
    }
    text += n;
    left -= static_cast<std::size_t>(n);
  }
}

const char* signal_name(int signal_number) noexcept {
  switch (signal_number) {
    case SIGSEGV:
      return "SIGSEGV";
    case SIGBUS:
      return "SIGBUS";
    case SIGFPE:
      return "SIGFPE";
    case SIGILL:
      return "SIGILL";
    case SIGABRT:
      return "SIGABRT";
  }
  return "a fatal signal";
}

void on_crash(int signal_number) {
  if (g_crashing.exchange(true)) {
    _exit(1);  // a second crash (another thread, or inside this handler)
  }
  const int saved_errno = errno;
  bool sent = false;
  // Each backend halts its own cycle before it sends anything (hal::HardwareInterface).
  for (auto& slot : g_armed) {
    if (hal::HardwareInterface* hw = slot.load(); hw != nullptr) {
      sent = hw->emergency_stop() || sent;
    }
  }
  write_text(program_invocation_short_name);  // glibc's, set before main: no call
  write_text(": fatal: ");
  write_text(signal_name(signal_number));
  write_text(sent ? " (a crash in the controller): drives sent quick stop, then disable voltage"
                  : " (a crash in the controller)");
  write_text("; exit 1\n");
  errno = saved_errno;
  _exit(1);
}

// The calling thread's alternate stack, released when the thread ends.
class SignalStack {
 public:
  SignalStack() {
    const std::size_t size = std::max<std::size_t>(64 * 1024, 4 * SIGSTKSZ);
    memory_ = std::make_unique<char[]>(size);
    stack_t stack{};
    stack.ss_sp = memory_.get();
    stack.ss_size = size;
    stack.ss_flags = 0;
    installed_ = sigaltstack(&stack, nullptr) == 0;
  }
  ~SignalStack() {
    if (installed_) {
      stack_t off{};
      off.ss_flags = SS_DISABLE;
      (void)sigaltstack(&off, nullptr);
    }
  }
  SignalStack(const SignalStack&) = delete;
  SignalStack& operator=(const SignalStack&) = delete;

 private:
  std::unique_ptr<char[]> memory_;
  bool installed_ = false;
};

}  // namespace

void install_signal_stack() {
  thread_local const SignalStack stack;
  (void)stack;
}

void install_crash_handlers(bool force) {
  struct sigaction action {};
  action.sa_handler = on_crash;
  sigemptyset(&action.sa_mask);
  // On the thread's alternate stack (a stack overflow leaves no room on its own); a crash inside
  // the handler re-enters it and ends in _exit at once.
  action.sa_flags = SA_ONSTACK | SA_NODEFER;
  for (const int s : kCrashSignals) {
    struct sigaction old {};
    if (!force && sigaction(s, nullptr, &old) == 0 && old.sa_handler != SIG_DFL &&
        old.sa_handler != on_crash) {
      continue;  // the program handles it itself
    }
    sigaction(s, &action, nullptr);
  }
}

void install_fail_safe() {
  install_stop_signal_handlers();
  install_crash_handlers(true);
  install_signal_stack();
}

bool arm_crash_stop(hal::HardwareInterface& hardware) noexcept {
  for (auto& slot : g_armed) {
    hal::HardwareInterface* expected = nullptr;
    if (slot.compare_exchange_strong(expected, &hardware)) {
      return true;
    }
  }
  return false;
}

void disarm_crash_stop(hal::HardwareInterface& hardware) noexcept {
  for (auto& slot : g_armed) {
    hal::HardwareInterface* expected = &hardware;
    (void)slot.compare_exchange_strong(expected, nullptr);
  }
}

}  // namespace kr210::control
