#pragma once
/// The RSI backend (backend: rsi): a KUKA KR C4 with RSI drives the loop over UDP.
///
/// The KRC sends a <Rob> packet every RSI cycle; the backend paces the loop on it
/// (paced_period, wait_cycle), read() maps the packet's AIPos to the model's joints, write()
/// answers that packet within the cycle with AK = KUKA(command) - the first packet's ASPos (or
/// AIPos), the IPOC echoed. Everything that can go wrong on the wire is counted (counters()):
/// malformed packets (answered with the last correction where their IPOC can be read),
/// duplicates, missed cycles, late replies, increases of the KRC's Delay. Faults, as a read or
/// write error whose message starts with the fault's name:
/// - `rsi_silent`: no packet for silence_timeout_s;
/// - `rsi_axiscorr`: a correction outside the AXISCORR window, refused before it is sent (the last
///   accepted correction is sent instead, so the KRC holds);
/// - `rsi_missed`: missed_cycle policy fault, max_consecutive missed cycles in a row.
/// Between activate() and the loop's first wait_cycle a set-up thread answers with the start
/// correction, so starting the loop costs the KRC no cycle. deactivate() ends the correction
/// phase with <Stop>1</Stop>. The gripper has no I/O here: actions are counted and reported done.
/// Lifecycle calls: set-up thread. wait_cycle/read/write: control thread, no allocation.

#include "kr210/config/rsi.hpp"
#include "kr210/hal/hardware.hpp"
#include "kr210/rsi_backend/protocol.hpp"

#include <atomic>
#include <cstdint>
#include <thread>

namespace kr210::rsi {

/// A snapshot of the wire counters (any thread).
struct RsiCounters {
  std::uint64_t packets = 0;          ///< <Rob> received (valid ones)
  std::uint64_t replies = 0;          ///< <Sen> sent
  std::uint64_t malformed = 0;        ///< <Rob> refused by the parser
  std::uint64_t duplicates = 0;       ///< a packet whose IPOC is not newer than the last one
  std::uint64_t missed = 0;           ///< cycles the KRC sent that got no reply (stale or absent)
  std::uint64_t late = 0;             ///< replies sent more than one cycle after their packet came
  std::uint64_t delay_increases = 0;  ///< the KRC's Delay D grew
  std::uint64_t krc_delay = 0;        ///< the last Delay D
  std::uint64_t refused = 0;          ///< corrections refused (outside AXISCORR)
  std::uint64_t gripper_actions = 0;  ///< open/close commands (no gripper I/O: reported only)
  std::uint64_t last_ipoc = 0;
};

class RsiHardware : public hal::HardwareInterface {
 public:
  explicit RsiHardware(config::RsiConfig config);
  ~RsiHardware() override;

  [[nodiscard]] const char* name() const noexcept override { return "rsi"; }
  [[nodiscard]] hal::Status configure() override;
  [[nodiscard]] hal::Status activate() override;
  [[nodiscard]] hal::Status deactivate() override;
  [[nodiscard]] hal::Status shutdown() override;

  [[nodiscard]] hal::Duration paced_period() const noexcept override;
  [[nodiscard]] bool wait_cycle(hal::Duration timeout, std::int64_t& begin_ns) noexcept override;
  [[nodiscard]] hal::ReturnType read(hal::Duration time, hal::Duration period) noexcept override;
  [[nodiscard]] hal::ReturnType write(hal::Duration time, hal::Duration period) noexcept override;

  [[nodiscard]] RsiCounters counters() const noexcept;
  /// The UDP port bound (after configure; useful with listen port 0 in tests).
  [[nodiscard]] int bound_port() const noexcept { return bound_port_; }
  [[nodiscard]] const config::RsiConfig& config() const noexcept { return config_; }

 private:
  enum class Pending : std::uint8_t { none, valid, malformed };
  /// Takes every datagram waiting, keeps the newest; counts the rest. Control or set-up thread.
  Pending drain(std::int64_t now_ns) noexcept;
  bool send_reply(std::uint64_t ipoc, bool stop) noexcept;
  void keeper_main() noexcept;
  void stop_keeper() noexcept;

  config::RsiConfig config_;
  int fd_ = -1;
  int bound_port_ = 0;
  std::int64_t period_ns_ = 0;

  // The packet being answered and who sent it (sockaddr_in storage).
  alignas(8) std::array<unsigned char, 16> peer_{};
  bool have_peer_ = false;
  std::array<char, kMaxPacketBytes + 1> rx_{};
  std::array<char, 512> tx_{};
  RobPacket packet_{};
  Pending pending_ = Pending::none;
  std::uint64_t pending_ipoc_ = 0;
  std::int64_t pending_ns_ = 0;
  std::int64_t last_packet_ns_ = 0;
  std::int64_t last_begin_ns_ = 0;
  int missed_in_row_ = 0;
  bool silent_ = false;

  Axes reference_deg_{};  ///< ASPos (or AIPos) of the first packet
  Axes ak_deg_{};         ///< the last correction sent (accepted)
  hal::JointVector last_q_ = hal::JointVector::Zero();
  std::int64_t last_q_ns_ = 0;
  hal::GripperAction last_gripper_ = hal::GripperAction::hold;

  std::thread keeper_;
  std::atomic<bool> keeper_stop_{false};

  struct AtomicCounters {
    std::atomic<std::uint64_t> packets{0}, replies{0}, malformed{0}, duplicates{0}, missed{0},
        late{0}, delay_increases{0}, krc_delay{0}, refused{0}, gripper_actions{0}, last_ipoc{0};
  } counters_;
};

}  // namespace kr210::rsi
