#include "kr210/control/rt_setup.hpp"

#include <spdlog/spdlog.h>

#include <alloca.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstring>

namespace kr210::control {
namespace {

std::string errno_text(int error) {
  return std::string(std::strerror(error)) + (error == EPERM
                                                  ? " (run as root or raise RLIMIT_RTPRIO/"
                                                    "RLIMIT_MEMLOCK)"
                                                  : "");
}

// Touches `bytes` of stack below the caller so the first cycles take no page faults.
[[gnu::noinline]] void prefault_stack(std::size_t bytes) {
  auto* stack = static_cast<volatile unsigned char*>(alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) {
    stack[i] = 0;
  }
}

constexpr std::size_t kStackMarginBytes = 256 * 1024;

// Bytes of this thread's stack below the caller's frame that can be touched, less the margin;
// 0 when the stack cannot be inspected.
std::size_t usable_stack_bytes() {
  pthread_attr_t attr;
  if (pthread_getattr_np(pthread_self(), &attr) != 0) {
    return 0;
  }
  void* base = nullptr;
  std::size_t size = 0;
  const int error = pthread_attr_getstack(&attr, &base, &size);
  pthread_attr_destroy(&attr);
  if (error != 0 || base == nullptr) {
    return 0;
  }
  volatile char here = 0;
  const auto sp = reinterpret_cast<std::uintptr_t>(&here);
  const auto low = reinterpret_cast<std::uintptr_t>(base);  // the stack grows down to `low`
  if (sp <= low) {
    return 0;
  }
  const std::size_t left = sp - low;
  return left > kStackMarginBytes ? left - kStackMarginBytes : 0;
}

std::atomic<int> g_signal{0};

void on_stop_signal(int signal_number) {  // internal linkage: no clash with other handlers
  g_signal.store(signal_number, std::memory_order_relaxed);
}

}  // namespace

bool RtReport::all_granted() const noexcept {
  for (const auto& step : steps) {
    if (step.requested && !step.granted) {
      return false;
    }
  }
  return true;
}

RtReport apply_realtime_setup(const config::RealtimeConfig& config) {
  RtReport report;
  if (config.lock_memory) {
#if defined(__SANITIZE_ADDRESS__)
    report.steps.push_back(
        {"mlockall", true, false, "skipped: AddressSanitizer build (shadow memory)"});
#else
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      report.steps.push_back({"mlockall", true, true, "MCL_CURRENT | MCL_FUTURE"});
    } else {
      report.steps.push_back({"mlockall", true, false, errno_text(errno)});
    }
#endif
  } else {
    report.steps.push_back(
        {"mlockall", false, false, "not requested (realtime.lock_memory: false)"});
  }

  if (config.fifo_priority > 0) {
    sched_param param{};
    param.sched_priority = config.fifo_priority;
    const int error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    const std::string asked = "priority " + std::to_string(config.fifo_priority);
    if (error == 0) {
      report.steps.push_back({"SCHED_FIFO", true, true, asked});
    } else {
      report.steps.push_back({"SCHED_FIFO", true, false, asked + ": " + errno_text(error)});
    }
  } else {
    report.steps.push_back(
        {"SCHED_FIFO", false, false, "not requested (realtime.fifo_priority: 0)"});
  }

  if (config.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(config.cpu, &set);
    const int error = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    const std::string asked = "CPU " + std::to_string(config.cpu);
    if (error == 0) {
      report.steps.push_back({"affinity", true, true, asked});
    } else {
      report.steps.push_back({"affinity", true, false, asked + ": " + errno_text(error)});
    }
  } else {
    report.steps.push_back({"affinity", false, false, "not requested (realtime.cpu: -1)"});
  }

  if (config.prefault_stack_bytes > 0) {
    // Never more than this thread's stack holds: touching past its end is a SIGSEGV with the
    // drives enabled. What is left of the stack, less a margin for the loop itself, bounds it.
    const auto wanted = static_cast<std::size_t>(config.prefault_stack_bytes);
    const std::size_t room = usable_stack_bytes();
    const std::size_t bytes = std::min(wanted, room);
    prefault_stack(bytes);
    if (bytes == wanted) {
      report.steps.push_back({"prefault stack", true, true, std::to_string(bytes) + " bytes"});
    } else {
      report.steps.push_back({"prefault stack", true, false,
                              std::to_string(wanted) + " bytes asked, " + std::to_string(bytes) +
                                  " pre-faulted: the thread's stack has no more room (" +
                                  std::to_string(kStackMarginBytes) + " bytes kept for the loop)"});
    }
  } else {
    report.steps.push_back({"prefault stack", false, false, "not requested"});
  }
  return report;
}

void log_report(const RtReport& report) {
  for (const auto& step : report.steps) {
    if (!step.requested) {
      spdlog::info("rt setup: {}: {}", step.name, step.detail);
    } else if (step.granted) {
      spdlog::info("rt setup: {}: granted ({})", step.name, step.detail);
    } else {
      spdlog::warn("rt setup: {}: refused ({})", step.name, step.detail);
    }
  }
}

void install_stop_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: a blocking wait in main returns with EINTR
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGHUP, &action, nullptr);  // a closed terminal or a supervisor's reload: stop too
  // A closed pipe (`run | head -1`, a log reader gone): the write fails with EPIPE, the run goes
  // on to its controlled stop instead of ending where it stood.
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  sigaction(SIGPIPE, &ignore, nullptr);
}

int stop_signal_received() noexcept {
  return g_signal.load(std::memory_order_relaxed);
}

void reset_stop_signal() noexcept {
  g_signal.store(0, std::memory_order_relaxed);
}

}  // namespace kr210::control
