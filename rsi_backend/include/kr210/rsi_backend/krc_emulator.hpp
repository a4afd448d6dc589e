#pragma once
/// An emulated KR C4 with RSI (what kr210-krc runs): sends <Rob> every 4 or 12 ms from its own
/// clock, moves its axes toward start + AK with the KR210's axis speed limits and a servo lag,
/// applies AXISCORR (clamp) and AXISCORRMON (stop), counts late or wrong replies and stops at
/// Timeout with a KSS29002-like message, and can inject jitter, loss, duplicated and malformed
/// packets. KrcModel is the sans-I/O part (time passed in); run_krc() puts it on a UDP socket.
/// Neither is for the control thread (the runner logs and allocates at start-up).

#include "kr210/rsi_backend/protocol.hpp"

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>

namespace kr210::rsi {

struct KrcOptions {
  int cycle_ms = 4;
  std::string sentype = "KR210CTL";
  Axes start_deg{0, -90, 90, 0, 0, 0};  ///< where RSI starts (KUKA HOME by default)
  /// AXISCORR (AK is clamped into it) and AXISCORRMON (|AK| beyond: RSI stops), as the shipped
  /// context config/rsi/kr210ctl.rsix sets them: KUKA's axis ranges seen from HOME.
  Axes axiscorr_lower_deg{-185, -50, -210, -350, -125, -350};
  Axes axiscorr_upper_deg{185, 85, 65, 350, 125, 350};
  Axes axiscorrmon_max_deg{185, 85, 210, 350, 125, 350};
  Axes speed_deg_s{123, 115, 112, 179, 172, 219};  ///< KR 210 axis speeds
  double servo_lag_s = 0.008;                      ///< first-order lag of AIPos behind ASPos
  int timeout = 100;  ///< ETHERNET object's Timeout: late replies that stop RSI
};

/// Why the emulated RSI stopped sending.
enum class KrcStop : std::uint8_t {
  running,
  timeout,
  axiscorrmon,
  stop_requested,
  cycles,
  silence
};
[[nodiscard]] const char* to_string(KrcStop s) noexcept;

struct KrcCounters {
  std::uint64_t sent = 0;           ///< <Rob> packets (including duplicates and malformed)
  std::uint64_t replies = 0;        ///< <Sen> accepted (right IPOC within the cycle)
  std::uint64_t late = 0;           ///< cycles whose reply did not come in time (Delay D)
  std::uint64_t ipoc_mismatch = 0;  ///< replies carrying another IPOC
  std::uint64_t wrong_type = 0;     ///< replies whose Type is not SENTYPE
  std::uint64_t bad_replies = 0;    ///< replies the parser refused (count as lost)
  std::uint64_t clamped = 0;        ///< cycles an AK was clamped to AXISCORR
  std::uint64_t lost = 0, duplicated = 0, malformed = 0;  ///< injected
  std::uint64_t malformed_answered = 0;  ///< malformed cycles whose reply still came in time
  double max_abs_ak_deg = 0.0;           ///< the largest |AK| accepted, any axis
};

class KrcModel {
 public:
  explicit KrcModel(KrcOptions options);

  /// The packet of the next cycle (IPOC advances by cycle_ms, a millisecond stamp): first ends
  /// the previous cycle (its reply missing counts late; Timeout stops), then moves the axes one
  /// cycle. Returns false once stopped.
  bool next_cycle(RobPacket& out) noexcept;
  /// A reply from the PC.
  void on_reply(std::string_view text) noexcept;

  [[nodiscard]] KrcStop stopped() const noexcept { return stop_; }
  void stop(KrcStop why) noexcept { stop_ = why; }
  /// Counts what the runner injected into the cycle just built.
  void note_injection(bool lost, bool duplicated, bool malformed) noexcept {
    counters_.lost += lost ? 1 : 0;
    counters_.duplicated += duplicated ? 1 : 0;
    counters_.malformed += malformed ? 1 : 0;
    malformed_cycle_ = malformed;
  }
  [[nodiscard]] const KrcCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const Axes& aipos() const noexcept { return aipos_; }
  [[nodiscard]] const Axes& aspos() const noexcept { return aspos_; }
  [[nodiscard]] const Axes& ak() const noexcept { return ak_; }
  [[nodiscard]] std::uint64_t ipoc() const noexcept { return ipoc_; }
  /// A KSS-like message for the stop ("KSS29002 Signal flow (running): Object ETHERNET1 returns
  /// error RSITimeout"), empty while running.
  [[nodiscard]] std::string stop_message() const;
  [[nodiscard]] const KrcOptions& options() const noexcept { return options_; }

 private:
  KrcOptions options_;
  Axes aspos_{}, aipos_{}, ak_{};
  std::uint64_t ipoc_ = 0;
  bool answered_ = true;  ///< the current cycle's reply came
  bool first_ = true;
  bool malformed_cycle_ = false;
  KrcStop stop_ = KrcStop::running;
  int monitor_axis_ = -1;
  double monitor_value_ = 0.0;
  KrcCounters counters_{};
};

struct KrcRunOptions {
  KrcOptions krc;
  std::string target_address = "127.0.0.1";  ///< the PC (ethernet XML <IP>)
  int target_port = 49152;
  std::uint64_t max_cycles = 0;       ///< 0: until stopped
  std::uint64_t silence_after = 0;    ///< stop sending after this many cycles (0: never)
  int jitter_us = 0;                  ///< each send delayed by uniform [0, jitter_us]
  std::uint64_t loss_every = 0;       ///< drop every n-th packet (0: none)
  std::uint64_t duplicate_every = 0;  ///< send every n-th packet twice
  std::uint64_t malformed_every = 0;  ///< corrupt every n-th packet (its IPOC kept readable)
  std::uint64_t seed = 1;             ///< of the jitter
  std::FILE* log = nullptr;           ///< every packet sent and received, one line each
};

/// Runs the emulated KRC on a UDP socket (bound to an ephemeral port on 127.0.0.1 unless
/// `bind_address`) until it stops or `quit` turns true. Returns the model at the end.
KrcModel run_krc(const KrcRunOptions& options, const std::atomic<bool>& quit);

}  // namespace kr210::rsi
