#include "kr210/config/yaml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace kr210::config {
namespace {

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

std::string type_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "null";
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    default:
      return "nothing";
  }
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

YamlNode::YamlNode(YAML::Node node, std::string file, std::string path, YAML::Mark mark)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)), mark_(mark) {}

YamlNode YamlNode::load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    throw ConfigError(path, "", 0, 0, "no readable file", "a YAML configuration file");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return load_string(buffer.str(), path);
}

YamlNode YamlNode::load_string(const std::string& text, const std::string& name) {
  try {
    YAML::Node root = YAML::Load(text);
    return YamlNode(root, name, "", root.Mark());
  } catch (const YAML::ParserException& e) {
    throw ConfigError(name, "", e.mark.line + 1, e.mark.column + 1,
                      "a YAML syntax error (" + e.msg + ")", "valid YAML");
  }
}

int YamlNode::line() const {
  return mark_.is_null() ? 0 : mark_.line + 1;
}
int YamlNode::column() const {
  return mark_.is_null() ? 0 : mark_.column + 1;
}

void YamlNode::fail(const std::string& found, const std::string& expected) const {
  throw ConfigError(file_, path_, line(), column(), found, expected);
}

std::string YamlNode::text() const {
  return type_name(node_);
}

void YamlNode::require_map() const {
  if (!node_.IsMap()) {
    fail(type_name(node_), "a mapping");
  }
}

bool YamlNode::has(std::string_view key) const {
  return node_.IsMap() && node_[std::string(key)].IsDefined();
}

std::optional<YamlNode> YamlNode::get(std::string_view key) const {
  require_map();
  YAML::Node child = node_[std::string(key)];
  if (!child.IsDefined()) {
    return std::nullopt;
  }
  return YamlNode(child, file_, join_path(path_, key), child.Mark());
}

YamlNode YamlNode::operator[](std::string_view key) const {
  require_map();
  YAML::Node child = node_[std::string(key)];
  if (!child.IsDefined()) {
    // Point at the parent mapping: the key itself is not in the file.
    throw ConfigError(file_, join_path(path_, key), line(), column(), "no such key (missing)",
                      "key '" + std::string(key) + "' to be present");
  }
  return YamlNode(child, file_, join_path(path_, key), child.Mark());
}

void YamlNode::expect_keys(std::initializer_list<std::string_view> allowed) const {
  expect_keys(std::vector<std::string>(allowed.begin(), allowed.end()));
}

void YamlNode::expect_keys(const std::vector<std::string>& allowed) const {
  require_map();
  for (const auto& entry : node_) {
    const std::string key = entry.first.as<std::string>();
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) {
      continue;
    }
    std::string expected = "one of";
    std::string nearest;
    std::size_t best = 1000;
    for (const auto& name : allowed) {
      expected += " '" + name + "'";
      const std::size_t distance = edit_distance(key, name);
      if (distance < best) {
        best = distance;
        nearest = name;
      }
    }
    if (!nearest.empty() && best <= 3) {
      expected += " (did you mean '" + nearest + "'?)";
    }
    throw ConfigError(file_, join_path(path_, key), entry.first.Mark().line + 1,
                      entry.first.Mark().column + 1, "unknown key '" + key + "'", expected);
  }
}

std::vector<YamlNode> YamlNode::items(int expected_size) const {
  if (!node_.IsSequence()) {
    fail(type_name(node_), expected_size >= 0
                               ? "a sequence of " + std::to_string(expected_size) + " items"
                               : "a sequence");
  }
  if (expected_size >= 0 && static_cast<int>(node_.size()) != expected_size) {
    fail("a sequence of " + std::to_string(node_.size()) + " items",
         "a sequence of " + std::to_string(expected_size) + " items");
  }
  std::vector<YamlNode> out;
  out.reserve(node_.size());
  for (std::size_t i = 0; i < node_.size(); ++i) {
    YAML::Node child = node_[i];
    out.push_back(YamlNode(child, file_, path_ + "[" + std::to_string(i) + "]", child.Mark()));
  }
  return out;
}

std::vector<std::string> YamlNode::keys() const {
  require_map();
  std::vector<std::string> out;
  for (const auto& entry : node_)
    out.push_back(entry.first.as<std::string>());
  return out;
}

double YamlNode::as_double() const {
  if (!node_.IsScalar()) {
    fail(type_name(node_), "a finite number");
  }
  double value = 0.0;
  if (!YAML::convert<double>::decode(node_, value)) {
    fail(type_name(node_), "a finite number");
  }
  if (!std::isfinite(value)) {
    fail(type_name(node_), "a finite number (not NaN or infinite)");
  }
  return value;
}

double YamlNode::as_double(double min, double max) const {
  const double value = as_double();
  if (value < min || value > max) {
    std::ostringstream range;
    range << "a number in [" << min << ", " << max << "]";
    fail(type_name(node_), range.str());
  }
  return value;
}

double YamlNode::as_positive() const {
  const double value = as_double();
  if (!(value > 0.0)) {
    fail(type_name(node_), "a number > 0");
  }
  return value;
}

std::int64_t YamlNode::as_int() const {
  std::int64_t value = 0;
  if (!node_.IsScalar() || !YAML::convert<std::int64_t>::decode(node_, value)) {
    fail(type_name(node_), "an integer");
  }
  return value;
}

std::int64_t YamlNode::as_int(std::int64_t min, std::int64_t max) const {
  const std::int64_t value = as_int();
  if (value < min || value > max) {
    fail(type_name(node_),
         "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return value;
}

bool YamlNode::as_bool() const {
  bool value = false;
  if (!node_.IsScalar() || !YAML::convert<bool>::decode(node_, value)) {
    fail(type_name(node_), "true or false");
  }
  return value;
}

std::string YamlNode::as_string() const {
  if (!node_.IsScalar()) {
    fail(type_name(node_), "a string");
  }
  return node_.Scalar();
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
  fail(type_name(node_), expected);
}

}  // namespace kr210::config
