// Signal and crash handling shared by `run` and `pick-place` (see fail_safe.hpp).
#include "fail_safe.hpp"

#include "kr210/can_backend/can_hardware.hpp"
#include "kr210/control/rt_setup.hpp"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>

namespace kr210::cli {
namespace {

std::atomic<can_backend::CanHardware*> g_can{nullptr};
std::atomic<bool> g_crashing{false};

constexpr int kCrashSignals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT};

void write_text(const char* text) noexcept {
  std::size_t left = std::strlen(text);
  while (left > 0) {
    const ssize_t n = ::write(STDERR_FILENO, text, left);
    if (n <= 0) {
      return;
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

// Only async-signal-safe calls: atomics, send(2)/write(2) (in emergency_stop/_disable),
// nanosleep, _exit.
void on_crash(int signal_number) {
  if (g_crashing.exchange(true)) {
    _exit(1);  // a second crash (another thread, or inside this handler)
  }
  write_text("kr210ctl: fatal: ");
  write_text(signal_name(signal_number));
  can_backend::CanHardware* can = g_can.load();
  if (can != nullptr && can->emergency_stop()) {
    write_text(" (a crash in the controller): drives sent quick stop");
    timespec pause{0, 50'000'000};  // the quick-stop ramp of the emulated drives is immediate
    (void)nanosleep(&pause, nullptr);
    (void)can->emergency_disable();
    write_text(", then disable voltage");
  } else {
    write_text(" (a crash in the controller)");
  }
  write_text("; exit 1\n");
  _exit(1);
}

void apply_test_crash(can_backend::CanHardware& can) {
  const char* env = std::getenv("KR210_TEST_CRASH");
  if (env == nullptr || *env == '\0') {
    return;
  }
  const std::string text = env;
  const auto at = text.find('@');
  const std::string kind = text.substr(0, at);
  double after_s = 0.5;
  if (at != std::string::npos) {
    try {
      std::size_t used = 0;
      after_s = std::stod(text.substr(at + 1), &used);
      if (used != text.size() - at - 1 || !(after_s >= 0.0 && after_s < 3600.0)) {
        throw std::invalid_argument("range");
      }
    } catch (const std::exception&) {
      throw std::runtime_error("KR210_TEST_CRASH='" + text +
                               "': expected segv|abort|throw[@SECONDS], 0 <= SECONDS < 3600");
    }
  }
  const int code = kind == "segv" ? 1 : kind == "abort" ? 2 : kind == "throw" ? 3 : 0;
  if (code == 0) {
    throw std::runtime_error("KR210_TEST_CRASH='" + text + "': expected segv, abort or throw");
  }
  can.set_test_crash(code, after_s);
}

}  // namespace

FailSafe::FailSafe() {
  control::install_stop_signal_handlers();
  struct sigaction action {};
  action.sa_handler = on_crash;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_NODEFER;
  for (const int s : kCrashSignals) {
    sigaction(s, &action, nullptr);
  }
}

FailSafe::~FailSafe() {
  disarm();
  struct sigaction action {};
  action.sa_handler = SIG_DFL;
  sigemptyset(&action.sa_mask);
  for (const int s : kCrashSignals) {
    sigaction(s, &action, nullptr);
  }
}

FailSafe::Armed FailSafe::arm(hal::HardwareInterface& hardware) {
  auto* can = dynamic_cast<can_backend::CanHardware*>(&hardware);
  if (can != nullptr) {
    apply_test_crash(*can);
  }
  g_can.store(can);
  return Armed(*this);
}

void FailSafe::disarm() noexcept {
  g_can.store(nullptr);
}

}  // namespace kr210::cli
