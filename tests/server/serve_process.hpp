#pragma once
// Test support of tests/server: the real `kr210ctl serve` as a child process, and a minimal
// HTTP/1.1 client over a raw socket (so a test can also send what no library would: garbage,
// oversized headers, bodies beyond the limit).
#include "child_process.hpp"

#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace kr210::server::test {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

using kr210::testing::slurp;

inline std::string temp_dir(const std::string& tag) {
  const char* tmp = std::getenv("TMPDIR");
  std::string dir = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/kr210-serve-" +
                    std::to_string(::getpid()) + "-" + tag;
  ::mkdir(dir.c_str(), 0700);
  return dir;
}

struct Response {
  int status = 0;  ///< 0: no answer (connection failed or closed)
  std::string head;
  std::string body;
  [[nodiscard]] Json json() const {
    Json j = Json::parse(body, nullptr, false);
    return j;
  }
};

/// Sends `bytes` to host:port, reads until the peer closes (or `timeout`).
inline Response raw_request(const std::string& host, int port, const std::string& bytes,
                            std::chrono::milliseconds timeout = 10s) {
  Response r;
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    return r;
  }
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  ::inet_pton(AF_INET, host.c_str(), &addr.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return r;
  }
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) {
      break;  // the server may answer (413) and close before reading everything
    }
    sent += static_cast<std::size_t>(n);
  }
  std::string in;
  const auto end = Clock::now() + timeout;
  char buffer[8192];
  while (Clock::now() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) {
      // Content-Length known and complete: done without waiting for the close.
      const auto head_end = in.find("\r\n\r\n");
      if (head_end != std::string::npos) {
        const auto cl = in.find("Content-Length: ");
        if (cl != std::string::npos && cl < head_end) {
          const std::size_t length = std::stoul(in.substr(cl + 16));
          if (in.size() >= head_end + 4 + length) {
            break;
          }
        }
      }
      continue;
    }
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) {
      break;
    }
    in.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fd);
  if (in.rfind("HTTP/1.", 0) == 0 && in.size() > 12) {
    r.status = std::atoi(in.c_str() + 9);
  }
  const auto head_end = in.find("\r\n\r\n");
  r.head = in.substr(0, head_end);
  r.body = head_end == std::string::npos ? std::string() : in.substr(head_end + 4);
  return r;
}

inline Response http(const std::string& host, int port, const std::string& method,
                     const std::string& path, const std::string& body = "",
                     const std::string& extra_headers = "") {
  std::string req = method + " " + path + " HTTP/1.1\r\nHost: " + host +
                    "\r\nConnection: close\r\n" + extra_headers;
  if (method == "POST" || !body.empty()) {
    req +=
        "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
  }
  req += "\r\n" + body;
  return raw_request(host, port, req);
}

/// The first IPv4 address of this host that is not loopback, if any.
inline std::optional<std::string> non_loopback_ipv4() {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) {
    return std::nullopt;
  }
  std::optional<std::string> found;
  for (ifaddrs* a = list; a != nullptr && !found; a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) {
      continue;
    }
    char text[INET_ADDRSTRLEN];
    const auto* in = reinterpret_cast<sockaddr_in*>(a->ifa_addr);
    ::inet_ntop(AF_INET, &in->sin_addr, text, sizeof text);
    if (std::string(text).rfind("127.", 0) != 0) {
      found = text;
    }
  }
  ::freeifaddrs(list);
  return found;
}

/// A WebSocket client of /api/v1/stream: the handshake (with `headers`, e.g. an Origin), the
/// unmasked server frames (RFC 6455), pongs to the server's pings, and raw frames to send.
class StreamClient {
 public:
  StreamClient(int port, const std::string& query, const std::string& headers = "",
               int receive_buffer = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (receive_buffer > 0) {  // before connect: the window a client that stops reading offers
      (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    }
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      return;
    }
    const std::string req = "GET /api/v1/stream?" + query +
                            " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                            "\r\nUpgrade: websocket\r\n"
                            "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                            "Sec-WebSocket-Version: 13\r\n" +
                            headers + "\r\n";
    (void)::send(fd_, req.data(), req.size(), MSG_NOSIGNAL);
    while (buffer_.find("\r\n\r\n") == std::string::npos && fill(5s)) {
    }
    const auto end = buffer_.find("\r\n\r\n");
    if (end != std::string::npos) {
      head_ = buffer_.substr(0, end);
      buffer_.erase(0, end + 4);
    } else {
      head_ = buffer_;
    }
  }
  ~StreamClient() {
    if (fd_ >= 0) {
      ::close(fd_);
    }
  }
  StreamClient(const StreamClient&) = delete;
  StreamClient& operator=(const StreamClient&) = delete;

  [[nodiscard]] bool upgraded() const { return head_.rfind("HTTP/1.1 101", 0) == 0; }
  /// The answer's head (the refusal, when not upgraded), and what came after it.
  [[nodiscard]] const std::string& head() const { return head_; }
  [[nodiscard]] const std::string& pending() const { return buffer_; }
  /// The status code of the server's close frame, once one came (0: none yet).
  [[nodiscard]] int close_code() const { return close_code_; }

  /// Reads and discards everything until the server closes the connection (true), or
  /// `timeout` passes (false).
  bool drained_to_close(std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    char data[65536];
    while (Clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) {
        continue;
      }
      const ssize_t n = ::recv(fd_, data, sizeof data, 0);
      if (n <= 0) {
        return true;
      }
    }
    return false;
  }

  /// Sends one masked client frame (opcode, payload) as it is; false when the send failed.
  bool send_frame(int opcode, const std::string& payload) {
    std::string frame(1, static_cast<char>(0x80 | opcode));
    if (payload.size() < 126) {
      frame += static_cast<char>(0x80 | payload.size());
    } else if (payload.size() < 65536) {
      frame += static_cast<char>(0x80 | 126);
      frame += static_cast<char>(payload.size() >> 8);
      frame += static_cast<char>(payload.size() & 0xff);
    } else {
      frame += static_cast<char>(0x80 | 127);
      for (int i = 7; i >= 0; --i) {
        frame += static_cast<char>((static_cast<std::uint64_t>(payload.size()) >> (8 * i)) & 0xff);
      }
    }
    frame += std::string(4, '\0');  // mask key 0: the payload goes as it is
    frame += payload;
    std::size_t sent = 0;
    while (sent < frame.size()) {
      const ssize_t n = ::send(fd_, frame.data() + sent, frame.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) {
        return false;
      }
      sent += static_cast<std::size_t>(n);
    }
    return true;
  }

  /// The next text message, or nullopt after `timeout` or when the server closed.
  std::optional<Json> next(std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    for (;;) {
      if (buffer_.size() >= 2) {
        const auto b0 = static_cast<unsigned char>(buffer_[0]);
        const auto b1 = static_cast<unsigned char>(buffer_[1]);
        std::size_t header = 2;
        std::uint64_t length = b1 & 0x7f;
        if (length == 126 && buffer_.size() >= 4) {
          length = (static_cast<unsigned char>(buffer_[2]) << 8) |
                   static_cast<unsigned char>(buffer_[3]);
          header = 4;
        } else if (length == 127 && buffer_.size() >= 10) {
          length = 0;
          for (int i = 0; i < 8; ++i) {
            length = (length << 8) | static_cast<unsigned char>(buffer_[2 + i]);
          }
          header = 10;
        } else if (length >= 126) {
          header = 0;  // length bytes not all here yet
        }
        if (header != 0 && buffer_.size() >= header + length) {
          const std::string payload = buffer_.substr(header, length);
          buffer_.erase(0, header + length);
          const int opcode = b0 & 0x0f;
          if (opcode == 0x1) {
            return Json::parse(payload, nullptr, false);
          }
          if (opcode == 0x9) {
            (void)send_frame(0xA, payload);  // pong: a client that reads answers pings
          } else if (opcode == 0x8) {
            close_code_ = payload.size() >= 2 ? (static_cast<unsigned char>(payload[0]) << 8) |
                                                    static_cast<unsigned char>(payload[1])
                                              : 1005;
            return std::nullopt;
          }
          continue;
        }
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0 || !fill(left)) {
        return std::nullopt;
      }
    }
  }

 private:
  bool fill(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) {
      return false;
    }
    char data[16384];
    const ssize_t n = ::recv(fd_, data, sizeof data, 0);
    if (n <= 0) {
      return false;
    }
    buffer_.append(data, static_cast<std::size_t>(n));
    return true;
  }

  int fd_ = -1;
  std::string head_;
  std::string buffer_;
  int close_code_ = 0;
};

/// The real executables as child processes (tests/support/child_process.hpp).
using Process = kr210::testing::ChildProcess;

/// `kr210ctl serve ARGS --listen LISTEN --port-file F`, waited for until its port is known.
class Serve {
 public:
  Serve(const std::string& tag, std::vector<std::string> args,
        const std::string& listen = "127.0.0.1:0")
      : dir_(temp_dir(tag)) {
    const std::string port_file = dir_ + "/port";
    ::unlink(port_file.c_str());
    std::vector<std::string> argv = {KR210_CTL_EXE, "serve",       "--listen",
                                     listen,        "--port-file", port_file};
    argv.insert(argv.end(), args.begin(), args.end());
    process_ = std::make_unique<Process>(argv, dir_ + "/serve.out", dir_ + "/serve.err");
    const auto end = Clock::now() + 60s;
    while (Clock::now() < end && process_->running()) {
      const std::string text = slurp(port_file);
      if (!text.empty() && text.back() == '\n') {
        port_ = std::atoi(text.c_str());
        break;
      }
      std::this_thread::sleep_for(20ms);
    }
  }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  Process& process() { return *process_; }
  [[nodiscard]] std::string err() const { return process_->err(); }

  Response get(const std::string& path, const std::string& host = "127.0.0.1",
               const std::string& headers = "") const {
    return http(host, port_, "GET", path, "", headers);
  }
  Response post(const std::string& path, const Json& body = Json::object(),
                const std::string& host = "127.0.0.1", const std::string& headers = "") const {
    return http(host, port_, "POST", path, body.dump(), headers);
  }
  [[nodiscard]] Json status() const { return get("/api/v1/status").json(); }

  /// Polls GET /api/v1/jobs/ID until it is done, failed or cancelled (or `timeout`).
  Json wait_job(std::uint64_t id, std::chrono::seconds timeout = 120s) const {
    const auto end = Clock::now() + timeout;
    Json job;
    while (Clock::now() < end) {
      job = get("/api/v1/jobs/" + std::to_string(id)).json();
      const std::string state = job.value("state", "");
      if (state == "done" || state == "failed" || state == "cancelled") {
        return job;
      }
      std::this_thread::sleep_for(50ms);
    }
    return job;
  }

 private:
  std::string dir_;
  std::unique_ptr<Process> process_;
  int port_ = 0;
};

}  // namespace kr210::server::test
