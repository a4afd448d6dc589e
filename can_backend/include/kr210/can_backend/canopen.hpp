#pragma once
/// kr210::can_backend::canopen, the front door of the CiA 301 codec: pure encode/decode over Frame.
///
/// Sans-I/O (as lely-core and CANopenNode): nothing here touches a socket or reads a clock. Every
/// function is noexcept, allocation free and may run on the real-time thread. Decoders never read
/// at or past frame.len and return a Status; encoders return a Status for bad arguments and leave
/// the output frame fully written (len, flags, unused bytes zero) on success.
///
///   Frame f;
///   encode_nmt(NmtCommand::start, 0, f);                  // start all nodes
///   Heartbeat hb;
///   if (decode_heartbeat(rx, hb) == Status::ok && hb.state == NmtState::operational) ...

#include "kr210/can_backend/frame.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace kr210::can_backend::canopen {

using NodeId = std::uint8_t;  ///< 1..127; 0 means "all nodes" in NMT commands only
inline constexpr NodeId kMaxNodeId = 127;

/// Result of every encoder and decoder.
enum class Status : std::uint8_t {
  ok,
  wrong_length,    ///< len is not what this message needs
  wrong_cob_id,    ///< the identifier is not of this message class (or is extended)
  bad_command,     ///< unknown command specifier / NMT command / state byte
  bad_node,        ///< node id outside 1..127 (0 allowed only where stated)
  not_data_frame,  ///< RTR or error frame, or an invalid frame
  bad_mapping,     ///< PDO mapping invalid (too many entries, bits 0 or > 64, total too long)
  unsupported,     ///< valid CANopen, but not handled here (segmented / block SDO)
};

/// Short name of a status, for logs ("wrong_length").
[[nodiscard]] const char* to_string(Status s) noexcept;

// ---- COB-IDs (CiA 301 predefined connection set) ----------------------------------------------

inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcyBase = 0x080;  ///< + node id
inline constexpr std::uint32_t kCobTime = 0x100;
inline constexpr std::uint32_t kCobSdoTxBase = 0x580;  ///< server -> client, + node id
inline constexpr std::uint32_t kCobSdoRxBase = 0x600;  ///< client -> server, + node id
inline constexpr std::uint32_t kCobHeartbeatBase = 0x700;

/// TPDO n (1..4) of a node: 0x180/0x280/0x380/0x480 + id.
[[nodiscard]] constexpr std::uint32_t cob_tpdo(int n, NodeId node) noexcept {
  return static_cast<std::uint32_t>(0x080 + 0x100 * n + node);
}
/// RPDO n (1..4) of a node: 0x200/0x300/0x400/0x500 + id.
[[nodiscard]] constexpr std::uint32_t cob_rpdo(int n, NodeId node) noexcept {
  return static_cast<std::uint32_t>(0x100 + 0x100 * n + node);
}
[[nodiscard]] constexpr std::uint32_t cob_emcy(NodeId node) noexcept {
  return kCobEmcyBase + node;
}
[[nodiscard]] constexpr std::uint32_t cob_sdo_tx(NodeId node) noexcept {
  return kCobSdoTxBase + node;
}
[[nodiscard]] constexpr std::uint32_t cob_sdo_rx(NodeId node) noexcept {
  return kCobSdoRxBase + node;
}
[[nodiscard]] constexpr std::uint32_t cob_heartbeat(NodeId node) noexcept {
  return kCobHeartbeatBase + node;
}

enum class CobClass : std::uint8_t {
  nmt,
  sync,
  emcy,
  time,
  tpdo,
  rpdo,
  sdo_tx,
  sdo_rx,
  heartbeat,
  unknown,
};

struct CobInfo {
  CobClass cls = CobClass::unknown;
  NodeId node = 0;       ///< 0 for nmt, sync, time
  std::uint8_t pdo = 0;  ///< 1..4 for tpdo / rpdo
};

/// Classifies an 11-bit identifier by the predefined connection set.
[[nodiscard]] CobInfo classify(std::uint32_t cob_id) noexcept;

// ---- NMT (COB 0x000: [command, node]) --------------------------------------------------------

enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  enter_pre_operational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82,
};

struct NmtMessage {
  NmtCommand command = NmtCommand::start;
  NodeId node = 0;  ///< 0 = all nodes
};

[[nodiscard]] Status encode_nmt(NmtCommand command, NodeId node, Frame& out) noexcept;
[[nodiscard]] Status decode_nmt(const Frame& in, NmtMessage& out) noexcept;

// ---- SYNC (COB 0x080, 0 bytes, or 1 byte counter 1..240) --------------------------------------

/// counter 0 = no counter (0-byte SYNC), else 1..240.
[[nodiscard]] Status encode_sync(std::uint8_t counter, Frame& out) noexcept;
/// counter is 0 for a 0-byte SYNC.
[[nodiscard]] Status decode_sync(const Frame& in, std::uint8_t& counter) noexcept;

// ---- Heartbeat and boot-up (COB 0x700 + id, 1 byte state) -------------------------------------

enum class NmtState : std::uint8_t {
  boot_up = 0x00,
  stopped = 0x04,
  operational = 0x05,
  pre_operational = 0x7F,
};

struct Heartbeat {
  NodeId node = 0;
  NmtState state = NmtState::boot_up;
};

[[nodiscard]] Status encode_heartbeat(NodeId node, NmtState state, Frame& out) noexcept;
/// Accepts the toggle bit 7 cleared only (node guarding is not supported).
[[nodiscard]] Status decode_heartbeat(const Frame& in, Heartbeat& out) noexcept;

// ---- EMCY (COB 0x080 + id: error code u16, error register u8, 5 vendor bytes) ------------------

struct Emcy {
  NodeId node = 0;
  std::uint16_t error_code = 0;     ///< 0x0000 = error reset / no error
  std::uint8_t error_register = 0;  ///< object 0x1001
  std::array<std::uint8_t, 5> vendor{};
};

[[nodiscard]] Status encode_emcy(const Emcy& emcy, Frame& out) noexcept;
[[nodiscard]] Status decode_emcy(const Frame& in, Emcy& out) noexcept;

// ---- SDO, expedited (COB 0x600 + id requests, 0x580 + id responses, always 8 bytes) -----------

/// SDO abort codes (CiA 301 table 22).
enum class SdoAbort : std::uint32_t {
  none = 0,
  toggle_bit = 0x05030000,
  timeout = 0x05040000,
  bad_command = 0x05040001,
  out_of_memory = 0x05040005,
  unsupported_access = 0x06010000,
  write_only = 0x06010001,  ///< attempt to read a write-only object
  read_only = 0x06010002,   ///< attempt to write a read-only object
  no_object = 0x06020000,
  cannot_map = 0x06040041,
  pdo_too_long = 0x06040042,
  incompatible = 0x06040043,
  hardware = 0x06060000,
  length_mismatch = 0x06070010,
  length_too_high = 0x06070012,
  length_too_low = 0x06070013,
  no_subindex = 0x06090011,
  value_range = 0x06090030,
  value_too_high = 0x06090031,
  value_too_low = 0x06090032,
  general = 0x08000000,
  cannot_store = 0x08000020,
  device_state = 0x08000022,
};

enum class SdoKind : std::uint8_t {
  upload_request,     ///< client: read index/sub (ccs 2)
  upload_response,    ///< server: expedited data, 1..4 bytes (scs 2)
  download_request,   ///< client: expedited write, 1..4 bytes (ccs 1)
  download_response,  ///< server: write confirmed (scs 3)
  abort,              ///< either side: abort code in `value` (cs 4)
};

struct SdoMessage {
  SdoKind kind = SdoKind::upload_request;
  NodeId node = 0;  ///< the server's node id (from the COB-ID)
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t size = 0;    ///< data bytes 1..4 for upload_response / download_request, else 0
  std::uint32_t value = 0;  ///< data (little-endian, zero above size) or the abort code
};

/// Client -> server frame (upload_request, download_request or abort) on 0x600 + node.
[[nodiscard]] Status encode_sdo_request(const SdoMessage& msg, Frame& out) noexcept;
/// Server -> client frame (upload_response, download_response or abort) on 0x580 + node.
[[nodiscard]] Status encode_sdo_response(const SdoMessage& msg, Frame& out) noexcept;
/// Decodes a frame on 0x600 + id. Segmented / block initiate -> Status::unsupported.
[[nodiscard]] Status decode_sdo_request(const Frame& in, SdoMessage& out) noexcept;
/// Decodes a frame on 0x580 + id. A non-expedited upload response -> Status::unsupported.
[[nodiscard]] Status decode_sdo_response(const Frame& in, SdoMessage& out) noexcept;

// Shorthands.
[[nodiscard]] inline SdoMessage sdo_read(NodeId node, std::uint16_t index,
                                         std::uint8_t sub) noexcept {
  return {SdoKind::upload_request, node, index, sub, 0, 0};
}
[[nodiscard]] inline SdoMessage sdo_write(NodeId node, std::uint16_t index, std::uint8_t sub,
                                          std::uint8_t size, std::uint32_t value) noexcept {
  return {SdoKind::download_request, node, index, sub, size, value};
}
[[nodiscard]] inline SdoMessage sdo_abort(NodeId node, std::uint16_t index, std::uint8_t sub,
                                          SdoAbort code) noexcept {
  return {SdoKind::abort, node, index, sub, 0, static_cast<std::uint32_t>(code)};
}

// ---- PDO with a configured mapping ------------------------------------------------------------

inline constexpr std::size_t kMaxPdoEntries = 16;  ///< 8 for classical (8 x 8 bit), more for FD

/// One mapped object: (index, sub, length in bits 1..64), as in 0x1600 / 0x1A00 entries.
struct PdoEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bits = 0;
};

/// A PDO mapping: entries packed LSB first, in order, from byte 0.
struct PdoMapping {
  std::array<PdoEntry, kMaxPdoEntries> entries{};
  std::uint8_t count = 0;

  [[nodiscard]] std::span<const PdoEntry> view() const noexcept { return {entries.data(), count}; }
  /// Sum of entry lengths [bit].
  [[nodiscard]] std::size_t total_bits() const noexcept;
  /// Payload bytes (total bits rounded up).
  [[nodiscard]] std::size_t byte_length() const noexcept { return (total_bits() + 7) / 8; }
  /// Appends an entry; false when full.
  [[nodiscard]] bool add(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) noexcept;
};

/// Raw values, one per mapping entry, zero-extended to 64 bits (use sign_extend for signed
/// objects).
using PdoValues = std::array<std::uint64_t, kMaxPdoEntries>;

/// ok when every entry has 1..64 bits and the total fits a frame (64 bits classical, 512 FD).
[[nodiscard]] Status validate(const PdoMapping& mapping, bool fd) noexcept;

/// Packs values into a PDO frame on `cob_id`. Classical when !fd (<= 8 bytes); with fd the length
/// is padded to the next valid FD length with zeros and BRS is set.
[[nodiscard]] Status encode_pdo(std::uint32_t cob_id, const PdoMapping& mapping,
                                const PdoValues& values, bool fd, Frame& out) noexcept;
/// Unpacks a PDO received on `cob_id`. The length must equal the mapping's byte length (FD: its
/// padded FD length); a shorter or longer PDO is wrong_length (CiA 301 EMCY 0x8210 / 0x8220).
[[nodiscard]] Status decode_pdo(const Frame& in, std::uint32_t cob_id, const PdoMapping& mapping,
                                PdoValues& values) noexcept;

/// Sign-extends the low `bits` of raw (1..64) to int64.
[[nodiscard]] constexpr std::int64_t sign_extend(std::uint64_t raw, unsigned bits) noexcept {
  if (bits == 0 || bits >= 64) {
    return static_cast<std::int64_t>(raw);
  }
  const std::uint64_t m = std::uint64_t{1} << (bits - 1);
  const std::uint64_t v = raw & ((std::uint64_t{1} << bits) - 1);
  return static_cast<std::int64_t>((v ^ m) - m);
}

}  // namespace kr210::can_backend::canopen
