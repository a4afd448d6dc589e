#pragma once
/// Strict YAML reading for every kr210ctl configuration file.
///
/// Every value is read through a `YamlNode`, which knows its file and key path. Any problem
/// (missing key, unknown key, wrong type, non-finite number, out-of-range value) throws a
/// `ConfigError` whose message names the file, key path, line and column, what was found and what
/// is allowed. Set-up code only: this allocates and throws; never call it on the real-time path.

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace kr210::config {

/// A configuration error a user can act on: "file:line:col: key 'a.b': found X; expected Y".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, std::string key_path, int line, int column, std::string found,
              std::string expected);

  const std::string& file() const noexcept { return file_; }
  const std::string& key_path() const noexcept { return key_path_; }
  int line() const noexcept { return line_; }      ///< 1-based, 0 when unknown
  int column() const noexcept { return column_; }  ///< 1-based, 0 when unknown
  const std::string& found() const noexcept { return found_; }
  const std::string& expected() const noexcept { return expected_; }

 private:
  std::string file_;
  std::string key_path_;
  int line_;
  int column_;
  std::string found_;
  std::string expected_;
};

class YamlNode {
 public:
  /// Parses a file; a missing file or a YAML syntax error is a ConfigError.
  static YamlNode load_file(const std::string& path);
  /// Parses text; `name` stands for the file in messages.
  static YamlNode load_string(const std::string& text, const std::string& name);

  /// A required key of a mapping.
  YamlNode operator[](std::string_view key) const;
  /// An optional key of a mapping.
  std::optional<YamlNode> get(std::string_view key) const;
  bool has(std::string_view key) const;
  /// Throws on any key not in `allowed` (a typo), naming the nearest allowed key.
  void expect_keys(std::initializer_list<std::string_view> allowed) const;
  void expect_keys(const std::vector<std::string>& allowed) const;

  /// Elements of a sequence; `expected_size` < 0 accepts any length.
  std::vector<YamlNode> items(int expected_size = -1) const;
  /// Keys of a mapping, in file order.
  std::vector<std::string> keys() const;

  double as_double() const;                        ///< finite number
  double as_double(double min, double max) const;  ///< finite, within [min, max]
  double as_positive() const;                      ///< finite, > 0
  std::int64_t as_int() const;
  std::int64_t as_int(std::int64_t min, std::int64_t max) const;
  bool as_bool() const;
  std::string as_string() const;
  /// One of `choices`.
  std::string as_choice(std::initializer_list<std::string_view> choices) const;

  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  const std::string& file() const noexcept { return file_; }
  const std::string& path() const noexcept { return path_; }
  int line() const;
  int column() const;

  /// Throws a ConfigError at this node.
  [[noreturn]] void fail(const std::string& found, const std::string& expected) const;
  /// The value as written in the file (for messages).
  std::string text() const;

 private:
  YamlNode(YAML::Node node, std::string file, std::string path, YAML::Mark mark);
  void require_map() const;

  YAML::Node node_;
  std::string file_;
  std::string path_;
  YAML::Mark mark_;  // where this node (or, for a missing key, its parent) is in the file
};

}  // namespace kr210::config
