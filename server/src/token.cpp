// The bearer token of a non-loopback listener: one file, readable by its owner only.
#include "kr210/server/server.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace kr210::server {

std::string load_or_create_token(const std::string& path) {
  if (path.empty()) {
    throw std::runtime_error("token file: no path given (--token-file)");
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    if ((st.st_mode & 077) != 0) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
      throw std::runtime_error("token file " + path + " has mode " + mode +
                               ": it must be readable by its owner only (chmod 600 " + path + ")");
    }
    std::ifstream in(path);
    std::string token;
    std::getline(in, token);
    while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) {
      token.pop_back();
    }
    if (token.size() < 16) {
      throw std::runtime_error("token file " + path +
                               ": the token is missing or shorter than 16 characters");
    }
    return token;
  }
  if (errno != ENOENT) {
    throw std::runtime_error("token file " + path + ": " + std::strerror(errno));
  }
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
    if (ec) {
      throw std::runtime_error("token file " + path + ": cannot create " + parent.string() + ": " +
                               ec.message());
    }
  }
  unsigned char raw[32];
  {
    std::ifstream random("/dev/urandom", std::ios::binary);
    if (!random.read(reinterpret_cast<char*>(raw), sizeof raw)) {
      throw std::runtime_error("token file " + path + ": cannot read /dev/urandom");
    }
  }
  std::string token;
  static const char* hex = "0123456789abcdef";
  for (unsigned char b : raw) {
    token += hex[b >> 4];
    token += hex[b & 15];
  }
  // O_EXCL: never overwrite a file another process just created; 0600 from the start.
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    throw std::runtime_error("token file " + path + ": cannot create: " + std::strerror(errno));
  }
  const std::string line = token + "\n";
  const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  ::close(fd);
  if (!written) {
    throw std::runtime_error("token file " + path + ": write failed");
  }
  return token;
}

}  // namespace kr210::server
