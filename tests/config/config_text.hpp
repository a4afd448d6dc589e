#pragma once
// Config file texts for the tests of tests/config: the shipped files read whole, edited by string
// replacement, and the line a text is on (the loaders' errors name file, line and key).
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>

namespace kr210::config::test {

/// The whole file ("" if it cannot be read).
inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

/// `text` with the first `from` replaced by `to`; a test failure if `from` is not in it.
inline std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' not in the text";
  if (at != std::string::npos) {
    text.replace(at, from.size(), to);
  }
  return text;
}

/// 1-based line of the first occurrence of `needle` in `text`; -1 and a test failure if absent.
inline int line_of(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  if (at == std::string::npos) {
    ADD_FAILURE() << "'" << needle << "' not in the text";
    return -1;
  }
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

}  // namespace kr210::config::test
