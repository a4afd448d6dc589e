// The bearer token file: created 0600 with a fresh random token, read back the same, refused when
// others may read it.
#include "kr210/server/server.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>

namespace kr210::server {
namespace {

std::string scratch(const std::string& name) {
  const std::string dir = "/tmp/kr210-token-test-" + std::to_string(::getpid());
  ::mkdir(dir.c_str(), 0700);
  const std::string path = dir + "/" + name;
  ::unlink(path.c_str());
  return path;
}

TEST(ServerToken, CreatedOwnerOnlyAndStable) {
  const std::string path = scratch("sub/serve.token");
  const std::string token = load_or_create_token(path);
  EXPECT_EQ(token.size(), 64U);
  EXPECT_EQ(token.find_first_not_of("0123456789abcdef"), std::string::npos);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600U);
  EXPECT_EQ(load_or_create_token(path), token);
  const std::string other = scratch("other.token");
  EXPECT_NE(load_or_create_token(other), token);
}

TEST(ServerToken, RefusesAFileOthersCanRead) {
  const std::string path = scratch("open.token");
  std::ofstream(path) << "0123456789abcdef0123\n";
  ::chmod(path.c_str(), 0644);
  try {
    (void)load_or_create_token(path);
    FAIL() << "a 0644 token file was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("0644"), std::string::npos) << e.what();
  }
  ::chmod(path.c_str(), 0600);
  EXPECT_EQ(load_or_create_token(path), "0123456789abcdef0123");
  std::ofstream(path) << "short\n";
  EXPECT_THROW((void)load_or_create_token(path), std::runtime_error);
}

}  // namespace
}  // namespace kr210::server
