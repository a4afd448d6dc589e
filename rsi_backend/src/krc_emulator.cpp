#include "kr210/rsi_backend/krc_emulator.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace kr210::rsi {

const char* to_string(KrcStop s) noexcept {
  switch (s) {
    case KrcStop::running:
      return "running";
    case KrcStop::timeout:
      return "timeout";
    case KrcStop::axiscorrmon:
      return "axiscorrmon";
    case KrcStop::stop_requested:
      return "stop_requested";
    case KrcStop::cycles:
      return "cycles";
    case KrcStop::silence:
      return "silence";
  }
  return "unknown";
}

KrcModel::KrcModel(KrcOptions options) : options_(std::move(options)) {
  aspos_ = options_.start_deg;
  aipos_ = options_.start_deg;
  ipoc_ = 1'000'000;  // an arbitrary start stamp, as on a KRC that has run for a while
}

bool KrcModel::next_cycle(RobPacket& out) noexcept {
  if (stop_ != KrcStop::running) {
    return false;
  }
  if (!first_ && !answered_) {
    ++counters_.late;
    if (counters_.late >= static_cast<std::uint64_t>(options_.timeout)) {
      stop_ = KrcStop::timeout;
      return false;
    }
  }
  first_ = false;
  answered_ = false;
  malformed_cycle_ = false;
  const double dt = options_.cycle_ms * 1e-3;
  const double lag = 1.0 - std::exp(-dt / std::max(options_.servo_lag_s, 1e-6));
  bool clamped = false;
  for (std::size_t i = 0; i < 6; ++i) {
    const double corr =
        std::clamp(ak_[i], options_.axiscorr_lower_deg[i], options_.axiscorr_upper_deg[i]);
    clamped = clamped || corr != ak_[i];
    const double target = options_.start_deg[i] + corr;
    const double step = options_.speed_deg_s[i] * dt;
    aspos_[i] += std::clamp(target - aspos_[i], -step, step);
    aipos_[i] += (aspos_[i] - aipos_[i]) * lag;
    if (std::abs(aipos_[i] - aspos_[i]) < 1e-9) {
      aipos_[i] = aspos_[i];
    }
  }
  if (clamped) {
    ++counters_.clamped;
  }
  ipoc_ += static_cast<std::uint64_t>(options_.cycle_ms);
  out = RobPacket{};
  out.has_rist = out.has_rsol = out.has_aipos = out.has_aspos = out.has_delay = true;
  out.aipos_deg = aipos_;
  out.aspos_deg = aspos_;
  out.delay = counters_.late;
  out.ipoc = ipoc_;
  ++counters_.sent;
  return true;
}

void KrcModel::on_reply(std::string_view text) noexcept {
  if (stop_ != KrcStop::running) {
    return;
  }
  SenPacket p;
  if (parse_sen(text, p) != ParseError::none) {
    ++counters_.bad_replies;  // a reply the KRC cannot read counts as lost
    return;
  }
  if (options_.sentype != p.type.data()) {
    ++counters_.wrong_type;
    return;
  }
  if (p.ipoc != ipoc_ || answered_) {
    ++counters_.ipoc_mismatch;
    return;
  }
  answered_ = true;
  ++counters_.replies;
  if (malformed_cycle_) {
    ++counters_.malformed_answered;
  }
  if (p.has_ak) {
    for (std::size_t i = 0; i < 6; ++i) {
      if (std::abs(p.ak_deg[i]) > options_.axiscorrmon_max_deg[i]) {
        monitor_axis_ = static_cast<int>(i);
        monitor_value_ = p.ak_deg[i];
        stop_ = KrcStop::axiscorrmon;
        return;
      }
    }
    ak_ = p.ak_deg;
    for (const double a : ak_) {
      counters_.max_abs_ak_deg = std::max(counters_.max_abs_ak_deg, std::abs(a));
    }
  }
  if (p.stop) {
    stop_ = KrcStop::stop_requested;
  }
}

std::string KrcModel::stop_message() const {
  char text[256];
  switch (stop_) {
    case KrcStop::running:
      return {};
    case KrcStop::timeout:
      std::snprintf(text, sizeof text,
                    "KSS29002 Signal flow (running): Object ETHERNET1 returns error RSITimeout "
                    "(%llu late replies, Timeout %d)",
                    static_cast<unsigned long long>(counters_.late), options_.timeout);
      return text;
    case KrcStop::axiscorrmon:
      std::snprintf(text, sizeof text,
                    "AXISCORRMON: correction A%d %.3f deg exceeds MaxA%d %.1f deg; RSI stopped",
                    monitor_axis_ + 1, monitor_value_, monitor_axis_ + 1,
                    options_.axiscorrmon_max_deg[static_cast<std::size_t>(monitor_axis_)]);
      return text;
    case KrcStop::stop_requested:
      return "RSI_MOVECORR() ended by <Stop>1</Stop>";
    case KrcStop::cycles:
      return "cycle count reached";
    case KrcStop::silence:
      return "stopped sending (injected silence)";
  }
  return {};
}

}  // namespace kr210::rsi
