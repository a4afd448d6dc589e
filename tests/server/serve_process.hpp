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
