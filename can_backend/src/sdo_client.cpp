// The blocking SDO client: ClientTransfer (sdo.cpp) driven over an SdoLink with a timeout per
// answer and bounded attempts.
#include "kr210/can_backend/sdo_client.hpp"

#include "kr210/can_backend/error_names.hpp"

#include <cstdio>

namespace kr210::can_backend {

std::string object_text(std::uint16_t index, std::uint8_t sub) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04X:%02X", static_cast<unsigned>(index),
                static_cast<unsigned>(sub));
  return buf;
}

SdoClient::SdoClient(SdoLink& link, SdoClientOptions options) : link_(link), options_(options) {
  if (options_.attempts < 1) {
    throw std::invalid_argument("SDO client: attempts must be at least 1, got " +
                                std::to_string(options_.attempts));
  }
  if (options_.timeout.count() <= 0) {
    throw std::invalid_argument("SDO client: the timeout must be positive");
  }
}

bool SdoClient::run(sdo::ClientTransfer& transfer, std::uint32_t& abort_code) {
  using Progress = sdo::ClientTransfer::Progress;
  abort_code = 0;
  link_.send(transfer.first_request());
  auto deadline = std::chrono::steady_clock::now() + options_.timeout;
  for (;;) {
    const std::optional<Frame> f = link_.receive_sdo(transfer.node(), deadline);
    if (!f) {
      // The server may still be inside the transfer: tell it we gave up (CiA 301 0x05040000).
      link_.send(sdo::abort_frame(transfer.node(), transfer.index(), transfer.sub(),
                                  static_cast<std::uint32_t>(canopen::SdoAbort::timeout), true));
      return false;
    }
    Frame next;
    switch (transfer.on_response(*f, next)) {
      case Progress::send:
        link_.send(next);
        deadline = std::chrono::steady_clock::now() + options_.timeout;
        break;
      case Progress::done:
        return true;
      case Progress::aborted:
        if (transfer.aborted_by_client()) {
          link_.send(next);
        }
        abort_code = transfer.abort_code();
        return false;
      case Progress::ignored:
        break;
    }
  }
}

SdoResult SdoClient::try_upload(canopen::NodeId node, std::uint16_t index, std::uint8_t sub) {
  SdoResult result;
  result.data.resize(options_.max_upload_bytes);
  for (int attempt = 1; attempt <= options_.attempts; ++attempt) {
    result.attempts = attempt;
    auto t = sdo::ClientTransfer::upload(node, index, sub, result.data);
    if (run(t, result.abort_code)) {
      result.ok = true;
      result.segmented = t.segmented();
      result.data.resize(t.transferred());
      return result;
    }
  }
  result.data.clear();
  return result;
}

SdoResult SdoClient::try_download(canopen::NodeId node, std::uint16_t index, std::uint8_t sub,
                                  std::span<const std::uint8_t> data) {
  SdoResult result;
  for (int attempt = 1; attempt <= options_.attempts; ++attempt) {
    result.attempts = attempt;
    auto t = sdo::ClientTransfer::download(node, index, sub, data);
    if (run(t, result.abort_code)) {
      result.ok = true;
      result.segmented = t.segmented();
      return result;
    }
  }
  return result;
}

std::string SdoClient::failure_text(canopen::NodeId node, const char* what, std::uint16_t index,
                                    std::uint8_t sub, const SdoResult& result,
                                    std::chrono::milliseconds timeout) {
  const std::string attempts =
      std::to_string(result.attempts) + (result.attempts == 1 ? " attempt" : " attempts");
  if (result.abort_code == 0) {
    return "node " + std::to_string(node) + " does not answer: no SDO response to the " + what +
           " of " + object_text(index, sub) + " within " + std::to_string(timeout.count()) +
           " ms (" + attempts + ")";
  }
  return "node " + std::to_string(node) + ": SDO " + what + " of " + object_text(index, sub) +
         " aborted with " + names::describe_sdo_abort(result.abort_code) + " (" + attempts + ")";
}

std::vector<std::uint8_t> SdoClient::read(canopen::NodeId node, std::uint16_t index,
                                          std::uint8_t sub) {
  SdoResult r = try_upload(node, index, sub);
  if (!r.ok) {
    throw SdoError(failure_text(node, "read", index, sub, r, options_.timeout), node, index, sub,
                   r.abort_code, r.attempts);
  }
  return std::move(r.data);
}

std::string SdoClient::read_string(canopen::NodeId node, std::uint16_t index, std::uint8_t sub) {
  const std::vector<std::uint8_t> bytes = read(node, index, sub);
  std::string s(bytes.begin(), bytes.end());
  while (!s.empty() && s.back() == '\0') {
    s.pop_back();
  }
  return s;
}

std::uint32_t SdoClient::read_u32(canopen::NodeId node, std::uint16_t index, std::uint8_t sub) {
  const std::vector<std::uint8_t> bytes = read(node, index, sub);
  if (bytes.empty() || bytes.size() > 4) {
    throw SdoError("node " + std::to_string(node) + ": " + object_text(index, sub) + " has " +
                       std::to_string(bytes.size()) + " bytes, expected 1 to 4",
                   node, index, sub, static_cast<std::uint32_t>(canopen::SdoAbort::length_mismatch),
                   1);
  }
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    v |= static_cast<std::uint32_t>(bytes[i]) << (8 * i);
  }
  return v;
}

void SdoClient::write(canopen::NodeId node, std::uint16_t index, std::uint8_t sub,
                      std::span<const std::uint8_t> data) {
  const SdoResult r = try_download(node, index, sub, data);
  if (!r.ok) {
    throw SdoError(failure_text(node, "write", index, sub, r, options_.timeout), node, index, sub,
                   r.abort_code, r.attempts);
  }
}

void SdoClient::write_u32(canopen::NodeId node, std::uint16_t index, std::uint8_t sub,
                          std::uint8_t size, std::uint32_t value) {
  if (size < 1 || size > 4) {
    throw std::invalid_argument("SDO write of " + object_text(index, sub) + ": size " +
                                std::to_string(size) + " is not 1..4");
  }
  std::uint8_t bytes[4];
  for (std::uint8_t i = 0; i < 4; ++i) {
    bytes[i] = static_cast<std::uint8_t>(value >> (8 * i));
  }
  write(node, index, sub, std::span<const std::uint8_t>(bytes, size));
}

}  // namespace kr210::can_backend
