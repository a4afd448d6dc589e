#pragma once
/// Strict YAML reading for every kr210ctl configuration file.
///
/// Every value is read through a `YamlNode`, which knows its file and key path. Any problem
/// (missing key, unknown key, duplicate key, a non-scalar key, a second document, wrong type, a
/// quoted number, non-finite number, out-of-range value, a YAML syntax error, a file over
/// kMaxConfigBytes) throws a `ConfigError` whose message names the file, key path, line and
/// column, what was found and what is allowed. Set-up code only: this allocates and throws; never
/// call it on the real-time path.

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace kr210::config {

/// Longest configuration file read [bytes]: the shipped files are under 10 KiB; a longer file is
/// refused after reading at most this many bytes (plus one), so memory stays bounded.
inline constexpr std::size_t kMaxConfigBytes = std::size_t{1} << 20;  // 1 MiB
/// Deepest nesting of sequences and mappings accepted (the shipped files use 4).
inline constexpr int kMaxConfigDepth = 32;

/// A configuration error a user can act on: "file:line:col: key 'a.b': found X; expected Y".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, std::string key_path, int line, int column, std::string found,
              std::string expected);

  const std::string& file() const noexcept { return file_; }
  const std::string& key_path() const noexcept { return key_path_; }
  int line() const noexcept { return line_; }      ///< 1-based, 0 when unknown (no file)
  int column() const noexcept { return column_; }  ///< 1-based, 0 when unknown (no file)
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

namespace detail {
struct YamlDocument;
}

class YamlNode {
 public:
  /// Keys allowed at the top level, checked while parsing so a file of unknown keys fails at its
  /// first one; empty: checked only by the loader's expect_keys.
  using KeyList = std::span<const std::string_view>;

  /// Parses a file (at most kMaxConfigBytes); a missing file or any YAML problem is a ConfigError.
  static YamlNode load_file(const std::string& path, KeyList root_keys = {});
  /// Parses text; `name` stands for the file in messages.
  static YamlNode load_string(const std::string& text, const std::string& name,
                              KeyList root_keys = {});

  /// A required key of a mapping.
  YamlNode operator[](std::string_view key) const;
  /// An optional key of a mapping.
  std::optional<YamlNode> get(std::string_view key) const;
  bool has(std::string_view key) const;
  /// Throws on any key not in `allowed` (a typo), naming the nearest allowed key.
  void expect_keys(std::initializer_list<std::string_view> allowed) const;
  void expect_keys(const std::vector<std::string>& allowed) const;
  void expect_keys(KeyList allowed) const;

  /// Elements of a sequence; `expected_size` < 0 accepts any length.
  std::vector<YamlNode> items(int expected_size = -1) const;
  /// Keys of a mapping, in file order (each key once: duplicates are refused when parsing).
  std::vector<std::string> keys() const;

  double as_double() const;                        ///< finite number, unquoted
  double as_double(double min, double max) const;  ///< finite, within [min, max]
  double as_positive() const;                      ///< finite, > 0
  /// Decimal (no leading zero: 010 is octal to some readers, decimal to others) or 0x hex.
  std::int64_t as_int() const;
  std::int64_t as_int(std::int64_t min, std::int64_t max) const;
  bool as_bool() const;  ///< true or false (also True/TRUE, False/FALSE), unquoted
  /// A scalar, quoted or not.
  std::string as_string() const;
  /// One of `choices`.
  std::string as_choice(std::initializer_list<std::string_view> choices) const;

  bool is_map() const;
  bool is_sequence() const;
  bool is_null() const;
  const std::string& file() const noexcept;
  const std::string& path() const noexcept { return path_; }
  int line() const noexcept { return line_; }
  int column() const noexcept { return column_; }

  /// Throws a ConfigError at this node.
  [[noreturn]] void fail(const std::string& found, const std::string& expected) const;
  /// The value as written in the file (for messages; long scalars are shortened).
  std::string text() const;

 private:
  YamlNode(std::shared_ptr<const detail::YamlDocument> doc, std::uint32_t index, std::string path);
  void require_map() const;
  std::optional<std::uint32_t> find(std::string_view key) const;

  std::shared_ptr<const detail::YamlDocument> doc_;
  std::uint32_t index_;
  std::string path_;
  int line_;
  int column_;
};

}  // namespace kr210::config
