// kr210-krc: an emulated KUKA KR C4 running RSI (kr210::rsi::run_krc), the KRC side of
// `--backend rsi` on one machine.
//
//   kr210-krc [--address 127.0.0.1] [--port 49152] [--cycle-ms 4|12] [--sentype KR210CTL]
//             [--start-deg A1 .. A6] [--timeout 100] [--servo-lag-ms 8]
//             [--axiscorr-lower A1 .. A6] [--axiscorr-upper A1 .. A6] [--corrmon-max A1 .. A6]
//             [--cycles N] [--silence-after N] [--jitter-us N] [--loss-every N]
//             [--duplicate-every N] [--malformed-every N] [--seed N] [--log FILE] [--json]
//
// Sends <Rob> (RIst, RSol, AIPos, ASPos, Delay, IPOC) every cycle from its own clock to
// ADDRESS:PORT, the PC; moves its axes toward start + AK (AXISCORR clamps, the KR210's axis
// speeds, a first-order servo lag); counts replies that come late or with the wrong IPOC or
// Type, and at --timeout of them stops with a KSS29002-like message, as RSI does; AXISCORRMON
// (--corrmon-max) stops it too. <Stop>1</Stop> ends it (RSI_MOVECORR returns). The injections
// (jitter, loss, duplicates, malformed packets) exercise the PC side. --log writes every packet
// sent and received, one per line ("ms tx|rx|lost TEXT"). A summary goes to stderr (--json: as
// JSON on stdout). Exit status: 0 ended by Stop, --cycles, --silence-after or a signal; 1 RSI
// stopped on a fault (Timeout, AXISCORRMON); 2 bad arguments.
#include "kr210/rsi_backend/krc_emulator.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <sched.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <vector>

namespace {

std::atomic<bool> g_quit{false};
void on_signal(int) {
  g_quit.store(true);
}

bool six(const std::vector<double>& in, kr210::rsi::Axes& out) {
  if (in.empty()) {
    return true;
  }
  if (in.size() != 6) {
    return false;
  }
  for (std::size_t i = 0; i < 6; ++i) {
    out[i] = in[i];
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  kr210::rsi::KrcRunOptions run;
  std::vector<double> start, lower, upper, corrmon;
  std::string log_path;
  bool json = false;
  int fifo = 0;
  double lag_ms = run.krc.servo_lag_s * 1e3;
  CLI::App app{"kr210-krc: an emulated KUKA KR C4 with RSI (UDP)"};
  app.add_option("--address", run.target_address, "the PC's IPv4 address")->capture_default_str();
  app.add_option("--port", run.target_port, "the PC's port")
      ->check(CLI::Range(1, 65535))
      ->capture_default_str();
  app.add_option("--cycle-ms", run.krc.cycle_ms, "RSI cycle: 4 (#IPO_FAST) or 12 (#IPO)")
      ->check(CLI::IsMember({4, 12}))
      ->capture_default_str();
  app.add_option("--sentype", run.krc.sentype, "the Type replies must carry")
      ->capture_default_str();
  app.add_option("--start-deg", start, "start position A1..A6 [deg] (default HOME 0 -90 90 0 0 0)")
      ->expected(6);
  app.add_option("--timeout", run.krc.timeout, "late replies that stop RSI (ETHERNET Timeout)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--servo-lag-ms", lag_ms, "servo time constant [ms]")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  app.add_option("--axiscorr-lower", lower, "AXISCORR LowerLimA1..6 [deg]")->expected(6);
  app.add_option("--axiscorr-upper", upper, "AXISCORR UpperLimA1..6 [deg]")->expected(6);
  app.add_option("--corrmon-max", corrmon, "AXISCORRMON MaxA1..6 [deg]")->expected(6);
  app.add_option("--cycles", run.max_cycles, "stop after this many cycles (0: never)");
  app.add_option("--silence-after", run.silence_after, "stop sending after this many cycles");
  app.add_option("--jitter-us", run.jitter_us, "delay each send by up to this [us]")
      ->check(CLI::Range(0, 100000));
  app.add_option("--loss-every", run.loss_every, "drop every n-th packet");
  app.add_option("--duplicate-every", run.duplicate_every, "send every n-th packet twice");
  app.add_option("--malformed-every", run.malformed_every, "corrupt every n-th packet");
  app.add_option("--seed", run.seed, "seed of the jitter")->capture_default_str();
  app.add_option("--log", log_path, "write every packet sent and received to this file");
  app.add_flag("--json", json, "print the summary as JSON on stdout");
  app.add_option("--fifo", fifo, "run under SCHED_FIFO at this priority (0: no)")
      ->check(CLI::Range(0, 99));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (!six(start, run.krc.start_deg) || !six(lower, run.krc.axiscorr_lower_deg) ||
      !six(upper, run.krc.axiscorr_upper_deg) || !six(corrmon, run.krc.axiscorrmon_max_deg)) {
    std::fprintf(stderr, "kr210-krc: axis lists take six values\n");
    return 2;
  }
  run.krc.servo_lag_s = lag_ms * 1e-3;
  std::FILE* log = nullptr;
  if (!log_path.empty()) {
    log = std::fopen(log_path.c_str(), "w");
    if (log == nullptr) {
      std::fprintf(stderr, "kr210-krc: cannot open --log %s\n", log_path.c_str());
      return 2;
    }
    run.log = log;
  }
  if (fifo > 0) {
    sched_param param{};
    param.sched_priority = fifo;
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
      std::fprintf(stderr, "kr210-krc: SCHED_FIFO %d refused; running without it\n", fifo);
    }
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::fprintf(stderr, "kr210-krc: RSI every %d ms to %s:%d, SENTYPE %s\n", run.krc.cycle_ms,
               run.target_address.c_str(), run.target_port, run.krc.sentype.c_str());
  kr210::rsi::KrcStop stop = kr210::rsi::KrcStop::running;
  int status = 0;
  try {
    const kr210::rsi::KrcModel krc = kr210::rsi::run_krc(run, g_quit);
    stop = krc.stopped();
    const kr210::rsi::KrcCounters& c = krc.counters();
    status =
        stop == kr210::rsi::KrcStop::timeout || stop == kr210::rsi::KrcStop::axiscorrmon ? 1 : 0;
    if (status != 0) {
      std::fprintf(stderr, "kr210-krc: %s\n", krc.stop_message().c_str());
    }
    std::fprintf(
        stderr,
        "kr210-krc: %s after %llu packets: replies %llu late %llu ipoc_mismatch %llu "
        "wrong_type %llu bad_replies %llu clamped %llu; injected lost %llu duplicated "
        "%llu malformed %llu (answered %llu)\n",
        to_string(stop), static_cast<unsigned long long>(c.sent),
        static_cast<unsigned long long>(c.replies), static_cast<unsigned long long>(c.late),
        static_cast<unsigned long long>(c.ipoc_mismatch),
        static_cast<unsigned long long>(c.wrong_type),
        static_cast<unsigned long long>(c.bad_replies), static_cast<unsigned long long>(c.clamped),
        static_cast<unsigned long long>(c.lost), static_cast<unsigned long long>(c.duplicated),
        static_cast<unsigned long long>(c.malformed),
        static_cast<unsigned long long>(c.malformed_answered));
    if (json) {
      const auto axes = [](const kr210::rsi::Axes& a) {
        return std::vector<double>(a.begin(), a.end());
      };
      const nlohmann::json out{{"stop", to_string(stop)},
                               {"message", krc.stop_message()},
                               {"sent", c.sent},
                               {"replies", c.replies},
                               {"late", c.late},
                               {"ipoc_mismatch", c.ipoc_mismatch},
                               {"wrong_type", c.wrong_type},
                               {"bad_replies", c.bad_replies},
                               {"clamped", c.clamped},
                               {"lost", c.lost},
                               {"duplicated", c.duplicated},
                               {"malformed", c.malformed},
                               {"malformed_answered", c.malformed_answered},
                               {"max_abs_ak_deg", c.max_abs_ak_deg},
                               {"aipos_deg", axes(krc.aipos())},
                               {"aspos_deg", axes(krc.aspos())},
                               {"ak_deg", axes(krc.ak())}};
      std::printf("%s\n", out.dump().c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kr210-krc: %s\n", e.what());
    status = 2;
  }
  if (log != nullptr) {
    std::fclose(log);
  }
  return status;
}
