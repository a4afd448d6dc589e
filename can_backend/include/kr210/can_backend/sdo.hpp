#pragma once
/// kr210::can_backend::sdo: every SDO frame of an expedited or segmented transfer (CiA
/// 301 7.2.4.3), as one decoded struct both ways, and the client's transfer as a state machine over
/// it. Sans-I/O: frames in, frames out, no clock (the caller times out and restarts a transfer).
/// Everything here is noexcept and allocation free; buffers are the caller's.
///
///   std::array<std::uint8_t, 64> buf;
///   auto t = sdo::ClientTransfer::upload(3, 0x1008, 0, buf);
///   send(t.first_request());
///   for each frame f from 0x583:  switch (t.on_response(f, next)) { send: send(next) ... }
///   std::string_view name(reinterpret_cast<const char*>(buf.data()), t.transferred());
///
/// Block transfer is not supported: a server offering it is answered with an abort.

#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/frame.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace kr210::can_backend::sdo {

using canopen::NodeId;
using canopen::SdoAbort;
using canopen::Status;

inline constexpr std::size_t kExpeditedBytes = 4;  ///< data bytes of an expedited transfer
inline constexpr std::size_t kSegmentBytes = 7;    ///< data bytes of one segment

enum class Command : std::uint8_t {
  // client -> server (COB 0x600 + id)
  initiate_upload,         ///< ccs 2: read index:sub
  initiate_download,       ///< ccs 1: expedited (data) or segmented (size)
  upload_segment_request,  ///< ccs 3, toggle
  download_segment,        ///< ccs 0, toggle, data, last
  // server -> client (COB 0x580 + id)
  initiate_upload_response,    ///< scs 2: expedited (data) or segmented (size)
  initiate_download_response,  ///< scs 3
  upload_segment,              ///< scs 0, toggle, data, last
  download_segment_response,   ///< scs 1, toggle
  // both ways
  abort,  ///< cs 4, abort_code
};

/// One SDO frame, decoded. Which fields count depends on `command` (see each field).
struct SdoFrame {
  Command command = Command::initiate_upload;
  NodeId node = 0;              ///< the server's node id (from the COB-ID)
  std::uint16_t index = 0;      ///< initiate frames and abort
  std::uint8_t sub = 0;         ///< initiate frames and abort
  bool expedited = false;       ///< initiate (download request / upload response): data in `data`
  bool size_indicated = false;  ///< initiate: `size` is given
  std::uint32_t size = 0;   ///< initiate: bytes of the whole object (expedited: `length` as well)
  bool toggle = false;      ///< segments and their responses
  bool last = false;        ///< segments: no more follow (c bit)
  std::uint8_t length = 0;  ///< data bytes in `data`: expedited 1..4, segment 0..7
  std::array<std::uint8_t, kSegmentBytes> data{};
  std::uint32_t abort_code = 0;  ///< abort
};

/// Decodes a frame on 0x600 + id (client -> server). Block transfer -> Status::unsupported,
/// an unknown command or a server command's specifier -> Status::bad_command.
[[nodiscard]] Status decode_request(const Frame& in, SdoFrame& out) noexcept;
/// Decodes a frame on 0x580 + id (server -> client).
[[nodiscard]] Status decode_response(const Frame& in, SdoFrame& out) noexcept;
/// Encodes a client -> server frame (a client command or abort) on 0x600 + node.
[[nodiscard]] Status encode_request(const SdoFrame& in, Frame& out) noexcept;
/// Encodes a server -> client frame (a server command or abort) on 0x580 + node.
[[nodiscard]] Status encode_response(const SdoFrame& in, Frame& out) noexcept;

/// An abort frame of either side (request = client -> server).
[[nodiscard]] Frame abort_frame(NodeId node, std::uint16_t index, std::uint8_t sub,
                                std::uint32_t code, bool request) noexcept;

/// The client side of one upload (read) or download (write): expedited when the object fits
/// 4 bytes (as the server chooses for uploads), segmented otherwise. Construct it, send
/// first_request(), then feed every frame from 0x580 + node to on_response until it returns
/// done or aborted. A transfer that times out is started again from a fresh object.
class ClientTransfer {
 public:
  enum class Progress : std::uint8_t {
    send,     ///< `next` holds the next request: send it and wait for the answer
    done,     ///< complete: transferred() bytes moved
    aborted,  ///< abort_code() says why; with aborted_by_client() `next` holds our abort frame
              ///< for the server (send it)
    ignored,  ///< not an answer of this transfer (another object, a late duplicate): wait on
  };

  /// Reads index:sub into `buffer` (at most buffer.size() bytes; a larger object aborts with
  /// 0x05040005 out of memory).
  [[nodiscard]] static ClientTransfer upload(NodeId node, std::uint16_t index, std::uint8_t sub,
                                             std::span<std::uint8_t> buffer) noexcept;
  /// Writes `data` (0..2^32-1 bytes; 1..4 expedited, others segmented) to index:sub. `data`
  /// must outlive the transfer.
  [[nodiscard]] static ClientTransfer download(NodeId node, std::uint16_t index, std::uint8_t sub,
                                               std::span<const std::uint8_t> data) noexcept;

  [[nodiscard]] Frame first_request() const noexcept;
  [[nodiscard]] Progress on_response(const Frame& in, Frame& next) noexcept;

  [[nodiscard]] std::size_t transferred() const noexcept { return offset_; }
  /// Bytes the server announced for an upload (0 if it did not say).
  [[nodiscard]] std::uint32_t announced_size() const noexcept { return announced_; }
  [[nodiscard]] std::uint32_t abort_code() const noexcept { return abort_code_; }
  [[nodiscard]] bool aborted_by_client() const noexcept { return client_abort_; }
  [[nodiscard]] bool segmented() const noexcept { return segmented_; }
  [[nodiscard]] bool is_upload() const noexcept { return upload_; }
  [[nodiscard]] NodeId node() const noexcept { return node_; }
  [[nodiscard]] std::uint16_t index() const noexcept { return index_; }
  [[nodiscard]] std::uint8_t sub() const noexcept { return sub_; }

 private:
  enum class Phase : std::uint8_t { initiate, segments, finished };
  [[nodiscard]] Progress client_abort(SdoAbort code, Frame& next) noexcept;
  [[nodiscard]] Progress next_download_segment(Frame& next) noexcept;
  [[nodiscard]] Progress on_upload(const SdoFrame& r, Frame& next) noexcept;
  [[nodiscard]] Progress on_download(const SdoFrame& r, Frame& next) noexcept;

  NodeId node_ = 0;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  bool upload_ = true;
  bool segmented_ = false;
  bool toggle_ = false;  // of the next segment (download) / expected segment (upload)
  bool client_abort_ = false;
  Phase phase_ = Phase::initiate;
  std::span<std::uint8_t> in_;         // upload buffer
  std::span<const std::uint8_t> out_;  // download data
  std::size_t offset_ = 0;
  std::size_t pending_ = 0;  // bytes in the download segment awaiting its response
  std::uint32_t announced_ = 0;
  std::uint32_t abort_code_ = 0;
};

}  // namespace kr210::can_backend::sdo
