#pragma once
/// The bus as `kr210ctl drives scan|status` see it: one SocketCAN socket that receives every
/// frame, notes what each node shows by itself (boot-up, heartbeat with its NMT state, EMCYs) and
/// serves as the SdoLink of an SdoClient (timeout and attempts from the bus file). Command-line
/// code: allocates, throws std::runtime_error when the interface cannot be opened (exit 1).
/// Only reads: it never sends NMT commands or writes to a drive.

#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/sdo_client.hpp"
#include "kr210/can_backend/socketcan.hpp"
#include "kr210/config/can.hpp"

#include <array>
#include <chrono>
#include <optional>
#include <vector>

namespace kr210::cli {

class DrivesBus final : public can_backend::SdoLink {
 public:
  using Clock = std::chrono::steady_clock;

  /// What a node showed without being asked, and whether it answered a probe.
  struct Seen {
    bool boot_up = false;
    bool heartbeat = false;
    std::optional<can_backend::canopen::NmtState> nmt;  ///< from the latest heartbeat
    std::vector<can_backend::canopen::Emcy> emcys;      ///< in order of arrival
    bool sdo_answer = false;                            ///< answered an SDO request (probe or read)
  };

  explicit DrivesBus(const config::CanConfig& config);

  void send(const can_backend::Frame& frame) override;
  std::optional<can_backend::Frame> receive_sdo(can_backend::canopen::NodeId node,
                                                Clock::time_point deadline) override;

  /// Takes in every frame until `deadline`.
  void listen_until(Clock::time_point deadline);
  /// Sends an SDO read of 0x1000 to every node in `nodes` (in bursts the interface queue takes)
  /// and listens until `answer_within` after the last one.
  void probe(const std::vector<int>& nodes, std::chrono::milliseconds answer_within);

  [[nodiscard]] const Seen& seen(int node) const {
    return seen_.at(static_cast<std::size_t>(node));
  }
  [[nodiscard]] can_backend::SdoClient& sdo() { return client_; }
  [[nodiscard]] const std::string& interface() const noexcept { return interface_; }

 private:
  void note(const can_backend::Frame& frame);
  std::optional<can_backend::Frame> next_frame(Clock::time_point deadline);

  std::string interface_;
  can_backend::SocketCan bus_;
  std::array<Seen, can_backend::canopen::kMaxNodeId + 1> seen_{};
  can_backend::SdoClient client_;
};

}  // namespace kr210::cli
