#pragma once
/// kr210::can_backend::SdoClient: blocking SDO reads and writes (expedited and segmented, see
/// sdo.hpp) with a timeout per answer and a bounded number of attempts, over an SdoLink. Set-up
/// and command-line code: allocates and throws SdoError with a message that names the node, the
/// object, the abort code with its name, the timeout and the attempts. One thread at a time.
///
/// Retries: an answer missing for `timeout`, a toggle error, or an abort (on a bus that corrupts
/// frames a flipped command byte reads as one) starts the whole transfer again, up to `attempts`
/// times; a write-only / read-only / missing object is answered the same each time, so it costs
/// only the round trips.

#include "kr210/can_backend/frame.hpp"
#include "kr210/can_backend/sdo.hpp"

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace kr210::can_backend {

/// Where an SdoClient sends its requests and gets its answers.
class SdoLink {
 public:
  SdoLink() = default;
  SdoLink(const SdoLink&) = delete;
  SdoLink& operator=(const SdoLink&) = delete;
  virtual ~SdoLink() = default;
  /// Sends one frame; throws std::runtime_error when the bus refuses it.
  virtual void send(const Frame& frame) = 0;
  /// The next frame on 0x580 + node received before `deadline`, or nullopt at the deadline.
  /// Every other frame is the link's (it may keep it, e.g. EMCYs and heartbeats).
  virtual std::optional<Frame> receive_sdo(canopen::NodeId node,
                                           std::chrono::steady_clock::time_point deadline) = 0;
};

struct SdoClientOptions {
  std::chrono::milliseconds timeout{20};  ///< per answer
  int attempts = 3;                       ///< whole-transfer tries, >= 1
  std::size_t max_upload_bytes = 1024;    ///< a larger object aborts with 0x05040005
};

/// A transfer that failed after every attempt.
struct SdoError : std::runtime_error {
  SdoError(const std::string& message, canopen::NodeId node, std::uint16_t index, std::uint8_t sub,
           std::uint32_t abort_code, int attempts)
      : std::runtime_error(message),
        node(node),
        index(index),
        sub(sub),
        abort_code(abort_code),
        attempts(attempts) {}
  canopen::NodeId node;
  std::uint16_t index;
  std::uint8_t sub;
  std::uint32_t abort_code;  ///< the last abort (0: no answer, timed out)
  int attempts;
  [[nodiscard]] bool timed_out() const noexcept { return abort_code == 0; }
};

/// The result of one transfer (see SdoClient::try_upload).
struct SdoResult {
  bool ok = false;
  std::uint32_t abort_code = 0;  ///< when !ok: the last abort, 0 = no answer
  int attempts = 0;              ///< used
  std::vector<std::uint8_t> data;
  bool segmented = false;
};

class SdoClient {
 public:
  SdoClient(SdoLink& link, SdoClientOptions options);

  /// One upload, every attempt; never throws for the drive's answer (throws only what the link
  /// throws).
  [[nodiscard]] SdoResult try_upload(canopen::NodeId node, std::uint16_t index, std::uint8_t sub);
  [[nodiscard]] SdoResult try_download(canopen::NodeId node, std::uint16_t index, std::uint8_t sub,
                                       std::span<const std::uint8_t> data);

  /// The bytes of index:sub. Throws SdoError.
  [[nodiscard]] std::vector<std::uint8_t> read(canopen::NodeId node, std::uint16_t index,
                                               std::uint8_t sub);
  /// A VISIBLE_STRING (trailing NULs cut). Throws SdoError.
  [[nodiscard]] std::string read_string(canopen::NodeId node, std::uint16_t index,
                                        std::uint8_t sub);
  /// An unsigned value of 1..4 bytes (little-endian). Throws SdoError, also when longer.
  [[nodiscard]] std::uint32_t read_u32(canopen::NodeId node, std::uint16_t index, std::uint8_t sub);
  /// Writes bytes / a value of `size` bytes. Throws SdoError.
  void write(canopen::NodeId node, std::uint16_t index, std::uint8_t sub,
             std::span<const std::uint8_t> data);
  void write_u32(canopen::NodeId node, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                 std::uint32_t value);

  [[nodiscard]] const SdoClientOptions& options() const noexcept { return options_; }

  /// "node 3: SDO read of 0x1008:00 aborted with 0x06020000 (object does not exist ...) (3
  /// attempts)" or "node 3 does not answer: no SDO response to the read of 0x1008:00 within 20 ms
  /// (3 attempts)". `what` is "read" or "write".
  [[nodiscard]] static std::string failure_text(canopen::NodeId node, const char* what,
                                                std::uint16_t index, std::uint8_t sub,
                                                const SdoResult& result,
                                                std::chrono::milliseconds timeout);

 private:
  // One attempt: true when done; `abort_code` set on an abort, 0 on a timeout.
  [[nodiscard]] bool run(sdo::ClientTransfer& transfer, std::uint32_t& abort_code);

  SdoLink& link_;
  SdoClientOptions options_;
};

/// "0x1008:00".
[[nodiscard]] std::string object_text(std::uint16_t index, std::uint8_t sub);

}  // namespace kr210::can_backend
