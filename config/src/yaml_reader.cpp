// Strict YAML reader. yaml-cpp's event parser feeds a small tree of our own (YamlDocument) instead
// of YAML::Load's node graph: that is where duplicate keys, non-scalar keys, a second document,
// tags and nesting depth are caught with their line and column, where the top-level keys are
// checked as they arrive (a file of unknown keys fails at its first line), and every yaml-cpp
// exception is turned into a ConfigError naming the file and the key being read.
#include "kr210/config/yaml_reader.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/exceptions.h>
#include <yaml-cpp/mark.h>
#include <yaml-cpp/parser.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unordered_map>

namespace kr210::config {

namespace detail {

struct YamlValue {
  enum class Kind : std::uint8_t { null, scalar, sequence, map };
  Kind kind = Kind::null;
  bool quoted = false;  // a quoted or block scalar: a string, never a number or a bool
  int line = 1;         // 1-based
  int column = 1;
  std::string scalar;
  // Sequence: the items; map: key, value, key, value, ... (keys are scalars).
  std::vector<std::uint32_t> children;
};

struct YamlDocument {
  std::string file;
  std::vector<YamlValue> values;  // [0] is the root
};

}  // namespace detail

namespace {

using detail::YamlDocument;
using detail::YamlValue;
using Kind = YamlValue::Kind;

constexpr std::size_t kMessageScalar = 60;  // longest value quoted in a message [chars]

std::string format_message(const std::string& file, const std::string& key_path, int line,
                           int column, const std::string& found, const std::string& expected) {
  std::ostringstream out;
  out << file;
  if (line > 0) {
    out << ':' << line << ':' << column;
  }
  out << ": key '" << (key_path.empty() ? "<root>" : key_path) << "': found " << found
      << "; expected " << expected;
  return out.str();
}

// A value as it may appear in a message: short, one line, printable.
std::string printable(std::string_view value) {
  std::string out;
  for (std::size_t i = 0; i < value.size() && out.size() < kMessageScalar; ++i) {
    const auto c = static_cast<unsigned char>(value[i]);
    if (c == '\n') {
      out += "\\n";
    } else if (c < 0x20 || c == 0x7F) {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xF];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (out.size() >= kMessageScalar) {
    out += "...";
  }
  return out;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j)
    row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string join_path(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

template <typename Names>
[[noreturn]] void throw_unknown_key(const std::string& file, const std::string& parent_path,
                                    std::string_view key, int line, int column,
                                    const Names& allowed) {
  std::string expected = "one of";
  std::string nearest;
  std::size_t best = 1000;
  constexpr std::size_t kLongestSuggested = 64;  // a longer key is no typo of ours
  for (const auto& name : allowed) {
    expected += " '" + std::string(name) + "'";
    if (key.size() <= kLongestSuggested) {
      const std::size_t distance = edit_distance(key, name);
      if (distance < best) {
        best = distance;
        nearest = std::string(name);
      }
    }
  }
  if (!nearest.empty() && best <= 3) {
    expected += " (did you mean '" + nearest + "'?)";
  }
  const std::string shown = printable(key);
  throw ConfigError(file, join_path(parent_path, shown), line, column,
                    "unknown key '" + shown + "'", expected);
}

std::string describe(const YamlValue& v) {
  switch (v.kind) {
    case Kind::null:
      return "null";
    case Kind::scalar:
      return v.quoted ? "the quoted string '" + printable(v.scalar) + "'"
                      : "'" + printable(v.scalar) + "'";
    case Kind::sequence:
      return "a sequence";
    case Kind::map:
      return "a mapping";
  }
  return "nothing";
}

int line_of(const YAML::Mark& m) {
  return m.is_null() || m.line < 0 ? 1 : m.line + 1;
}
int column_of(const YAML::Mark& m) {
  return m.is_null() || m.column < 0 ? 1 : m.column + 1;
}

// Builds a YamlDocument from parser events, refusing what a configuration file must not contain.
class Builder final : public YAML::EventHandler {
 public:
  Builder(YamlDocument& doc, YamlNode::KeyList root_keys) : doc_(doc), root_keys_(root_keys) {}

  int documents() const noexcept { return documents_; }

  // The key being read when the parser stopped (for syntax errors).
  std::string current_path() const {
    if (stack_.empty()) {
      return "";
    }
    const Frame& top = stack_.back();
    if (top.map && !top.want_key) {
      return join_path(top.path, printable(top.key));
    }
    if (!top.map) {
      return top.path + "[" + std::to_string(doc_.values[top.value].children.size()) + "]";
    }
    return top.path;
  }
  const YAML::Mark& last_mark() const noexcept { return last_; }

  void OnDocumentStart(const YAML::Mark& mark) override {
    last_ = mark;
    if (++documents_ > 1) {
      fail(mark, "", "a second YAML document",
           "one document per file (no '---' after the first document)");
    }
  }
  void OnDocumentEnd() override {}

  void OnNull(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    if (key_position()) {
      fail(mark, stack_.back().path, "an empty key", "a key name");
    }
    add(mark, Kind::null, false, {}, anchor);
  }

  void OnAlias(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    last_ = mark;
    if (key_position()) {
      fail(mark, stack_.back().path, "an alias used as a key", "a key name");
    }
    const auto it = anchors_.find(anchor);
    if (it == anchors_.end()) {
      fail(mark, value_path(), "an alias to an unknown anchor", "an alias to an anchor above");
    }
    for (const Frame& f : stack_) {
      if (f.value == it->second) {
        fail(mark, value_path(), "an alias to a node that contains it",
             "an alias to a complete node");
      }
    }
    attach(it->second);
  }

  void OnScalar(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t anchor,
                const std::string& value) override {
    last_ = mark;
    const bool quoted = tag == "!" || tag == "tag:yaml.org,2002:str";
    if (!quoted && tag != "?" && !tag.empty()) {
      fail(mark, key_position() ? stack_.back().path : value_path(),
           "the tag '" + printable(tag) + "'", "a value without a tag (quote strings instead)");
    }
    if (key_position()) {
      add_key(mark, value, quoted);
      return;
    }
    add(mark, Kind::scalar, quoted, value, anchor);
  }

  void OnSequenceStart(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value /*style*/) override {
    open(mark, tag, anchor, false);
  }
  void OnSequenceEnd() override { stack_.pop_back(); }

  void OnMapStart(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t anchor,
                  YAML::EmitterStyle::value /*style*/) override {
    open(mark, tag, anchor, true);
  }
  void OnMapEnd() override { stack_.pop_back(); }

 private:
  struct Frame {
    std::uint32_t value = 0;
    std::string path;
    bool map = false;
    bool want_key = true;
    std::string key;                                            // the key whose value comes next
    std::unordered_map<std::string, std::pair<int, int>> seen;  // key -> line, column
  };

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& path, const std::string& found,
                         const std::string& expected) const {
    throw ConfigError(doc_.file, path, line_of(mark), column_of(mark), found, expected);
  }

  bool key_position() const {
    return !stack_.empty() && stack_.back().map && stack_.back().want_key;
  }

  std::string value_path() const {
    if (stack_.empty()) {
      return "";
    }
    const Frame& top = stack_.back();
    if (top.map) {
      return join_path(top.path, printable(top.key));
    }
    return top.path + "[" + std::to_string(doc_.values[top.value].children.size()) + "]";
  }

  void add_key(const YAML::Mark& mark, const std::string& key, bool quoted) {
    Frame& top = stack_.back();
    const int line = line_of(mark);
    const int column = column_of(mark);
    if (const auto it = top.seen.find(key); it != top.seen.end()) {
      fail(mark, join_path(top.path, printable(key)),
           "the key '" + printable(key) + "' a second time (first at line " +
               std::to_string(it->second.first) + ", column " + std::to_string(it->second.second) +
               ")",
           "each key once in a mapping");
    }
    if (stack_.size() == 1 && !root_keys_.empty() &&
        std::find(root_keys_.begin(), root_keys_.end(), key) == root_keys_.end()) {
      throw_unknown_key(doc_.file, "", key, line, column, root_keys_);
    }
    top.seen.emplace(key, std::make_pair(line, column));
    YamlValue k;
    k.kind = Kind::scalar;
    k.quoted = quoted;
    k.line = line;
    k.column = column;
    k.scalar = key;
    const auto index = static_cast<std::uint32_t>(doc_.values.size());
    doc_.values.push_back(std::move(k));
    doc_.values[top.value].children.push_back(index);
    top.key = key;
    top.want_key = false;
  }

  std::uint32_t add(const YAML::Mark& mark, Kind kind, bool quoted, std::string scalar,
                    YAML::anchor_t anchor) {
    last_ = mark;
    YamlValue v;
    v.kind = kind;
    v.quoted = quoted;
    v.line = line_of(mark);
    v.column = column_of(mark);
    v.scalar = std::move(scalar);
    const auto index = static_cast<std::uint32_t>(doc_.values.size());
    doc_.values.push_back(std::move(v));
    if (anchor != YAML::NullAnchor) {
      anchors_[anchor] = index;
    }
    attach(index);
    return index;
  }

  void attach(std::uint32_t index) {
    if (stack_.empty()) {
      if (index != 0) {
        // The root must be values[0]: only an alias could put it elsewhere, and there is no
        // anchor before the root.
        fail(last_, "", "an alias as the document", "a mapping");
      }
      return;
    }
    Frame& top = stack_.back();
    doc_.values[top.value].children.push_back(index);
    if (top.map) {
      top.want_key = true;
    }
  }

  void open(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t anchor, bool map) {
    last_ = mark;
    const char* what = map ? "a mapping" : "a sequence";
    if (key_position()) {
      fail(mark, stack_.back().path, std::string(what) + " used as a key", "a key name");
    }
    if (tag != "?" && !tag.empty() && tag != "!") {
      fail(mark, value_path(), "the tag '" + printable(tag) + "'", "a value without a tag");
    }
    if (static_cast<int>(stack_.size()) >= kMaxConfigDepth) {
      fail(mark, value_path(),
           std::string(what) + " nested deeper than " + std::to_string(kMaxConfigDepth) + " levels",
           "at most " + std::to_string(kMaxConfigDepth) + " levels of nesting");
    }
    Frame f;
    f.path = value_path();
    f.map = map;
    f.value = add(mark, map ? Kind::map : Kind::sequence, false, {}, anchor);
    stack_.push_back(std::move(f));
  }

  YamlDocument& doc_;
  YamlNode::KeyList root_keys_;
  std::vector<Frame> stack_;
  std::unordered_map<YAML::anchor_t, std::uint32_t> anchors_;
  int documents_ = 0;
  YAML::Mark last_ = YAML::Mark::null_mark();
};

// Line and column of byte `offset` of `text` (1-based).
std::pair<int, int> position_of(std::string_view text, std::size_t offset) {
  const std::string_view head = text.substr(0, offset);
  const auto lines = std::count(head.begin(), head.end(), '\n');
  const std::size_t last_newline = head.rfind('\n');
  const std::size_t column =
      last_newline == std::string_view::npos ? offset : offset - last_newline - 1;
  return {static_cast<int>(lines) + 1, static_cast<int>(column) + 1};
}

[[noreturn]] void throw_too_long(const std::string& name, std::string_view text) {
  const auto [line, column] = position_of(text, kMaxConfigBytes);
  throw ConfigError(name, "", line, column,
                    "a file longer than " + std::to_string(kMaxConfigBytes) + " bytes",
                    "a configuration file of at most 1 MiB");
}

std::shared_ptr<const YamlDocument> parse(const std::string& text, const std::string& name,
                                          YamlNode::KeyList root_keys) {
  if (text.size() > kMaxConfigBytes) {
    throw_too_long(name, text);
  }
  auto doc = std::make_shared<YamlDocument>();
  doc->file = name;
  Builder builder(*doc, root_keys);
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    while (parser.HandleNextDocument(builder)) {
    }
  } catch (const YAML::Exception& e) {
    const YAML::Mark& mark = e.mark.is_null() ? builder.last_mark() : e.mark;
    throw ConfigError(name, builder.current_path(), line_of(mark), column_of(mark),
                      "a YAML syntax error (" + printable(e.msg) + ")", "valid YAML");
  }
  if (doc->values.empty()) {
    doc->values.emplace_back();  // an empty file: a null document at 1:1
  }
  return doc;
}

bool parse_double(std::string_view s, double& out) {
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
  }
  const std::string_view digits = !s.empty() && s.front() == '-' ? s.substr(1) : s;
  static constexpr std::string_view kInf[] = {".inf", ".Inf", ".INF"};
  static constexpr std::string_view kNan[] = {".nan", ".NaN", ".NAN"};
  for (auto inf : kInf) {
    if (digits == inf) {
      out = s.front() == '-' ? -std::numeric_limits<double>::infinity()
                             : std::numeric_limits<double>::infinity();
      return true;
    }
  }
  for (auto nan : kNan) {
    if (s == nan) {
      out = std::numeric_limits<double>::quiet_NaN();
      return true;
    }
  }
  if (digits.size() > 1 && digits[0] == '0' && digits[1] >= '0' && digits[1] <= '9') {
    return false;  // 010: octal to YAML 1.1 readers, decimal to others
  }
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  if (ec == std::errc::result_out_of_range) {
    out = std::numeric_limits<double>::infinity();  // 1e999: not finite
    return end == s.data() + s.size();
  }
  return ec == std::errc() && end == s.data() + s.size() && !s.empty();
}

bool parse_int(std::string_view s, std::int64_t& out) {
  bool negative = false;
  if (!s.empty() && (s.front() == '+' || s.front() == '-')) {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;
    s.remove_prefix(2);
  } else if (s.size() > 1 && s[0] == '0') {
    return false;  // 010: octal to YAML 1.1 readers, decimal to others
  }
  if (s.empty() || s.front() == '+' || s.front() == '-') {
    return false;
  }
  std::uint64_t magnitude = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), magnitude, base);
  if (ec != std::errc() || end != s.data() + s.size()) {
    return false;
  }
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  if (negative) {
    if (magnitude > kMax + 1) {
      return false;
    }
    out = magnitude == kMax + 1 ? std::numeric_limits<std::int64_t>::min()
                                : -static_cast<std::int64_t>(magnitude);
  } else {
    if (magnitude > kMax) {
      return false;
    }
    out = static_cast<std::int64_t>(magnitude);
  }
  return true;
}

}  // namespace

ConfigError::ConfigError(std::string file, std::string key_path, int line, int column,
                         std::string found, std::string expected)
    : std::runtime_error(format_message(file, key_path, line, column, found, expected)),
      file_(std::move(file)),
      key_path_(std::move(key_path)),
      line_(line),
      column_(column),
      found_(std::move(found)),
      expected_(std::move(expected)) {}

YamlNode::YamlNode(std::shared_ptr<const detail::YamlDocument> doc, std::uint32_t index,
                   std::string path)
    : doc_(std::move(doc)), index_(index), path_(std::move(path)) {
  const YamlValue& v = doc_->values[index_];
  line_ = v.line;
  column_ = v.column;
}

YamlNode YamlNode::load_file(const std::string& path, KeyList root_keys) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(path, "", 0, 0, "a directory", "a YAML configuration file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(path, "", 0, 0, "no readable file", "a YAML configuration file");
  }
  // Read at most one byte past the bound: a 50 MB file costs no more than a 1 MiB one.
  std::string text(kMaxConfigBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) {
    throw ConfigError(path, "", 0, 0, "a read error", "a readable YAML configuration file");
  }
  text.resize(static_cast<std::size_t>(in.gcount()));
  return load_string(text, path, root_keys);
}

YamlNode YamlNode::load_string(const std::string& text, const std::string& name,
                               KeyList root_keys) {
  return YamlNode(parse(text, name, root_keys), 0, "");
}

const std::string& YamlNode::file() const noexcept {
  return doc_->file;
}

bool YamlNode::is_map() const {
  return doc_->values[index_].kind == Kind::map;
}
bool YamlNode::is_sequence() const {
  return doc_->values[index_].kind == Kind::sequence;
}
bool YamlNode::is_null() const {
  return doc_->values[index_].kind == Kind::null;
}

void YamlNode::fail(const std::string& found, const std::string& expected) const {
  throw ConfigError(doc_->file, path_, line_, column_, found, expected);
}

std::string YamlNode::text() const {
  return describe(doc_->values[index_]);
}

void YamlNode::require_map() const {
  if (!is_map()) {
    fail(text(), "a mapping");
  }
}

std::optional<std::uint32_t> YamlNode::find(std::string_view key) const {
  const YamlValue& v = doc_->values[index_];
  if (v.kind != Kind::map) {
    return std::nullopt;
  }
  for (std::size_t i = 0; i + 1 < v.children.size(); i += 2) {
    if (doc_->values[v.children[i]].scalar == key) {
      return v.children[i + 1];
    }
  }
  return std::nullopt;
}

bool YamlNode::has(std::string_view key) const {
  return find(key).has_value();
}

std::optional<YamlNode> YamlNode::get(std::string_view key) const {
  require_map();
  const auto child = find(key);
  if (!child) {
    return std::nullopt;
  }
  return YamlNode(doc_, *child, join_path(path_, key));
}

YamlNode YamlNode::operator[](std::string_view key) const {
  require_map();
  const auto child = find(key);
  if (!child) {
    // Point at the parent mapping: the key itself is not in the file.
    throw ConfigError(doc_->file, join_path(path_, key), line_, column_, "no such key (missing)",
                      "key '" + std::string(key) + "' to be present");
  }
  return YamlNode(doc_, *child, join_path(path_, key));
}

void YamlNode::expect_keys(std::initializer_list<std::string_view> allowed) const {
  expect_keys(KeyList(allowed.begin(), allowed.size()));
}

void YamlNode::expect_keys(const std::vector<std::string>& allowed) const {
  const std::vector<std::string_view> views(allowed.begin(), allowed.end());
  expect_keys(KeyList(views));
}

void YamlNode::expect_keys(KeyList allowed) const {
  require_map();
  const YamlValue& v = doc_->values[index_];
  for (std::size_t i = 0; i + 1 < v.children.size(); i += 2) {
    const YamlValue& key = doc_->values[v.children[i]];
    if (std::find(allowed.begin(), allowed.end(), key.scalar) == allowed.end()) {
      throw_unknown_key(doc_->file, path_, key.scalar, key.line, key.column, allowed);
    }
  }
}

std::vector<YamlNode> YamlNode::items(int expected_size) const {
  const YamlValue& v = doc_->values[index_];
  if (v.kind != Kind::sequence) {
    fail(text(), expected_size >= 0 ? "a sequence of " + std::to_string(expected_size) + " items"
                                    : "a sequence");
  }
  if (expected_size >= 0 && v.children.size() != static_cast<std::size_t>(expected_size)) {
    fail("a sequence of " + std::to_string(v.children.size()) + " items",
         "a sequence of " + std::to_string(expected_size) + " items");
  }
  std::vector<YamlNode> out;
  out.reserve(v.children.size());
  for (std::size_t i = 0; i < v.children.size(); ++i) {
    out.push_back(YamlNode(doc_, v.children[i], path_ + "[" + std::to_string(i) + "]"));
  }
  return out;
}

std::vector<std::string> YamlNode::keys() const {
  require_map();
  const YamlValue& v = doc_->values[index_];
  std::vector<std::string> out;
  for (std::size_t i = 0; i + 1 < v.children.size(); i += 2)
    out.push_back(doc_->values[v.children[i]].scalar);
  return out;
}

double YamlNode::as_double() const {
  const YamlValue& v = doc_->values[index_];
  if (v.kind != Kind::scalar) {
    fail(text(), "a finite number");
  }
  if (v.quoted) {
    fail(text(), "a finite number, without quotes");
  }
  double value = 0.0;
  if (!parse_double(v.scalar, value)) {
    fail(text(), "a finite number (decimal, no leading 0)");
  }
  if (!std::isfinite(value)) {
    fail(text(), "a finite number (not NaN or infinite)");
  }
  return value;
}

double YamlNode::as_double(double min, double max) const {
  const double value = as_double();
  if (value < min || value > max) {
    std::ostringstream range;
    range << "a number in [" << min << ", " << max << "]";
    fail(text(), range.str());
  }
  return value;
}

double YamlNode::as_positive() const {
  const double value = as_double();
  if (!(value > 0.0)) {
    fail(text(), "a number > 0");
  }
  return value;
}

std::int64_t YamlNode::as_int() const {
  const YamlValue& v = doc_->values[index_];
  if (v.kind != Kind::scalar) {
    fail(text(), "an integer");
  }
  if (v.quoted) {
    fail(text(), "an integer, without quotes");
  }
  std::int64_t value = 0;
  if (!parse_int(v.scalar, value)) {
    fail(text(), "an integer (decimal without a leading 0, or 0x hex, within 64 bits)");
  }
  return value;
}

std::int64_t YamlNode::as_int(std::int64_t min, std::int64_t max) const {
  const std::int64_t value = as_int();
  if (value < min || value > max) {
    fail(text(), "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return value;
}

bool YamlNode::as_bool() const {
  const YamlValue& v = doc_->values[index_];
  if (v.kind != Kind::scalar) {
    fail(text(), "true or false");
  }
  if (v.quoted) {
    fail(text(), "true or false, without quotes");
  }
  if (v.scalar == "true" || v.scalar == "True" || v.scalar == "TRUE") {
    return true;
  }
  if (v.scalar == "false" || v.scalar == "False" || v.scalar == "FALSE") {
    return false;
  }
  fail(text(), "true or false");
}

std::string YamlNode::as_string() const {
  const YamlValue& v = doc_->values[index_];
  if (v.kind != Kind::scalar) {
    fail(text(), "a string");
  }
  return v.scalar;
}

std::string YamlNode::as_choice(std::initializer_list<std::string_view> choices) const {
  const std::string value = as_string();
  std::string expected = "one of";
  for (auto choice : choices) {
    if (value == choice) {
      return value;
    }
    expected += " '" + std::string(choice) + "'";
  }
  fail(text(), expected);
}

}  // namespace kr210::config
