#include "kr210/rsi_backend/protocol.hpp"

#include <charconv>
#include <cmath>
#include <cstring>

namespace kr210::rsi {

const char* to_string(ParseError e) noexcept {
  switch (e) {
    case ParseError::none:
      return "none";
    case ParseError::empty:
      return "empty";
    case ParseError::too_long:
      return "too_long";
    case ParseError::bad_root:
      return "bad_root";
    case ParseError::bad_syntax:
      return "bad_syntax";
    case ParseError::too_many:
      return "too_many";
    case ParseError::duplicate:
      return "duplicate";
    case ParseError::bad_number:
      return "bad_number";
    case ParseError::missing_attribute:
      return "missing_attribute";
    case ParseError::missing_ipoc:
      return "missing_ipoc";
    case ParseError::trailing_data:
      return "trailing_data";
  }
  return "unknown";
}

namespace {

constexpr int kMaxAttributes = 12;
constexpr std::size_t kMaxName = 32;
constexpr std::size_t kMaxValue = 64;

struct Attribute {
  std::string_view name;
  std::string_view value;
};

/// One flat element: <Name a="v" .../> or <Name a="v">text</Name>.
struct Element {
  std::string_view name;
  std::array<Attribute, kMaxAttributes> attributes{};
  int attribute_count = 0;
  std::string_view text;
};

bool is_space(char c) noexcept {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}
bool is_name_char(char c) noexcept {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.';
}

class Cursor {
 public:
  explicit Cursor(std::string_view text) noexcept : text_(text) {}
  void skip_space() noexcept {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      ++pos_;
    }
  }
  [[nodiscard]] bool at_end() const noexcept { return pos_ >= text_.size(); }
  [[nodiscard]] bool starts_with(std::string_view s) const noexcept {
    return text_.substr(pos_, s.size()) == s;
  }
  bool eat(std::string_view s) noexcept {
    if (!starts_with(s)) {
      return false;
    }
    pos_ += s.size();
    return true;
  }
  std::string_view name() noexcept {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && is_name_char(text_[pos_]) && pos_ - start < kMaxName) {
      ++pos_;
    }
    return text_.substr(start, pos_ - start);
  }
  /// Up to (not including) `stop`; false if `stop` does not come within `limit` characters or a
  /// '<' comes first.
  bool until(char stop, std::size_t limit, std::string_view& out) noexcept {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && pos_ - start <= limit) {
      const char c = text_[pos_];
      if (c == stop) {
        out = text_.substr(start, pos_ - start);
        return true;
      }
      if (c == '<' || c == '>' || c == '"' || c == '\'' || c == '&' || c == '\0') {
        return false;
      }
      ++pos_;
    }
    return false;
  }
  /// A processing instruction or XML declaration: <? ... ?>.
  bool skip_declaration() noexcept {
    if (!eat("<?")) {
      return true;
    }
    const std::size_t end = text_.find("?>", pos_);
    if (end == std::string_view::npos || end - pos_ > 128) {
      return false;
    }
    pos_ = end + 2;
    return true;
  }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
};

/// Reads attributes up to '>' or '/>'; `closed` tells which.
ParseError read_attributes(Cursor& c, Element& e, bool& self_closing) noexcept {
  e.attribute_count = 0;
  for (;;) {
    const bool had_space = [&] {
      const bool before =
          c.starts_with(" ") || c.starts_with("\t") || c.starts_with("\r") || c.starts_with("\n");
      c.skip_space();
      return before;
    }();
    if (c.eat("/>")) {
      self_closing = true;
      return ParseError::none;
    }
    if (c.eat(">")) {
      self_closing = false;
      return ParseError::none;
    }
    if (!had_space) {
      return ParseError::bad_syntax;
    }
    const std::string_view name = c.name();
    if (name.empty()) {
      return ParseError::bad_syntax;
    }
    c.skip_space();
    if (!c.eat("=")) {
      return ParseError::bad_syntax;
    }
    c.skip_space();
    char quote = '"';
    if (c.eat("'")) {
      quote = '\'';
    } else if (!c.eat("\"")) {
      return ParseError::bad_syntax;
    }
    std::string_view value;
    if (!c.until(quote, kMaxValue, value)) {
      return ParseError::bad_syntax;
    }
    (void)c.eat(quote == '"' ? "\"" : "'");
    if (e.attribute_count == kMaxAttributes) {
      return ParseError::too_many;
    }
    for (int i = 0; i < e.attribute_count; ++i) {
      if (e.attributes[static_cast<std::size_t>(i)].name == name) {
        return ParseError::duplicate;
      }
    }
    e.attributes[static_cast<std::size_t>(e.attribute_count++)] = {name, value};
  }
}

/// The root's start tag: <Name attrs>.
ParseError read_root(Cursor& c, std::string_view expected, Element& root) noexcept {
  c.skip_space();
  if (!c.skip_declaration()) {
    return ParseError::bad_syntax;
  }
  c.skip_space();
  if (!c.eat("<")) {
    return ParseError::bad_root;
  }
  root.name = c.name();
  if (root.name != expected) {
    return ParseError::bad_root;
  }
  bool self_closing = false;
  const ParseError e = read_attributes(c, root, self_closing);
  if (e != ParseError::none) {
    return e;
  }
  return self_closing ? ParseError::bad_root : ParseError::none;
}

/// The next child, or `end` true at the root's end tag.
ParseError read_child(Cursor& c, std::string_view root, Element& e, bool& end) noexcept {
  c.skip_space();
  end = false;
  if (c.eat("</")) {
    if (c.name() != root) {
      return ParseError::bad_root;
    }
    c.skip_space();
    if (!c.eat(">")) {
      return ParseError::bad_syntax;
    }
    c.skip_space();
    end = true;
    return c.at_end() ? ParseError::none : ParseError::trailing_data;
  }
  if (!c.eat("<")) {
    return c.at_end() ? ParseError::bad_root : ParseError::bad_syntax;
  }
  e.name = c.name();
  e.text = {};
  if (e.name.empty()) {
    return ParseError::bad_syntax;
  }
  bool self_closing = false;
  const ParseError a = read_attributes(c, e, self_closing);
  if (a != ParseError::none || self_closing) {
    return a;
  }
  if (!c.until('<', kMaxValue, e.text)) {
    return ParseError::bad_syntax;
  }
  if (!c.eat("</") || c.name() != e.name) {
    return ParseError::bad_syntax;
  }
  c.skip_space();
  return c.eat(">") ? ParseError::none : ParseError::bad_syntax;
}

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && is_space(s.front())) {
    s.remove_prefix(1);
  }
  while (!s.empty() && is_space(s.back())) {
    s.remove_suffix(1);
  }
  return s;
}

bool to_double(std::string_view s, double& out) noexcept {
  s = trim(s);
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
  }
  if (s.empty()) {
    return false;
  }
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(out);
}

bool to_u64(std::string_view s, std::uint64_t& out) noexcept {
  s = trim(s);
  if (s.empty()) {
    return false;
  }
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size();
}

const Attribute* find(const Element& e, std::string_view name) noexcept {
  for (int i = 0; i < e.attribute_count; ++i) {
    if (e.attributes[static_cast<std::size_t>(i)].name == name) {
      return &e.attributes[static_cast<std::size_t>(i)];
    }
  }
  return nullptr;
}

constexpr std::array<std::string_view, 6> kAxisNames{"A1", "A2", "A3", "A4", "A5", "A6"};
constexpr std::array<std::string_view, 6> kFrameNames{"X", "Y", "Z", "A", "B", "C"};

ParseError read_six(const Element& e, const std::array<std::string_view, 6>& names,
                    Axes& out) noexcept {
  for (std::size_t i = 0; i < 6; ++i) {
    const Attribute* a = find(e, names[i]);
    if (a == nullptr) {
      return ParseError::missing_attribute;
    }
    if (!to_double(a->value, out[i])) {
      return ParseError::bad_number;
    }
  }
  return ParseError::none;
}

/// Sets `seen` and refuses a second element of the same kind.
ParseError once(bool& seen) noexcept {
  if (seen) {
    return ParseError::duplicate;
  }
  seen = true;
  return ParseError::none;
}

/// The bounds both packets share before any parsing: not empty, not longer than one packet.
ParseError check_size(std::string_view text) noexcept {
  if (text.empty()) {
    return ParseError::empty;
  }
  return text.size() > kMaxPacketBytes ? ParseError::too_long : ParseError::none;
}

/// The bounded walk over a root's children, written once for <Rob> and <Sen>: `visit(e)` takes
/// one child and returns its error; more than kMaxElements children is too_many.
template <typename Visit>
ParseError for_each_child(Cursor& c, std::string_view root, Visit&& visit) noexcept {
  for (int n = 0;; ++n) {
    if (n > kMaxElements) {
      return ParseError::too_many;
    }
    Element e;
    bool end = false;
    if (const ParseError r = read_child(c, root, e, end); r != ParseError::none) {
      return r;
    }
    if (end) {
      return ParseError::none;
    }
    if (const ParseError r = visit(e); r != ParseError::none) {
      return r;
    }
  }
}

/// A six-value element (RIst, AIPos, AK, ...) that may come once.
ParseError read_six_once(const Element& e, bool& seen, const std::array<std::string_view, 6>& names,
                         Axes& out) noexcept {
  const ParseError r = once(seen);
  return r == ParseError::none ? read_six(e, names, out) : r;
}

/// An element whose text is an unsigned integer (IPOC) that may come once.
ParseError read_u64_once(const Element& e, bool& seen, std::uint64_t& value) noexcept {
  const ParseError r = once(seen);
  if (r == ParseError::none && !to_u64(e.text, value)) {
    return ParseError::bad_number;
  }
  return r;
}

}  // namespace

ParseError parse_rob(std::string_view text, RobPacket& out) noexcept {
  out = RobPacket{};
  if (const ParseError e = check_size(text); e != ParseError::none) {
    return e;
  }
  Cursor c(text);
  Element root;
  if (const ParseError e = read_root(c, "Rob", root); e != ParseError::none) {
    return e;
  }
  bool has_ipoc = false;
  const ParseError r = for_each_child(c, "Rob", [&](const Element& e) noexcept {
    if (e.name == "RIst") {
      return read_six_once(e, out.has_rist, kFrameNames, out.rist);
    }
    if (e.name == "RSol") {
      return read_six_once(e, out.has_rsol, kFrameNames, out.rsol);
    }
    if (e.name == "AIPos") {
      return read_six_once(e, out.has_aipos, kAxisNames, out.aipos_deg);
    }
    if (e.name == "ASPos") {
      return read_six_once(e, out.has_aspos, kAxisNames, out.aspos_deg);
    }
    if (e.name == "Delay") {
      const ParseError once_r = once(out.has_delay);
      if (once_r != ParseError::none) {
        return once_r;
      }
      const Attribute* d = find(e, "D");
      if (d == nullptr) {
        return ParseError::missing_attribute;
      }
      return to_u64(d->value, out.delay) ? ParseError::none : ParseError::bad_number;
    }
    if (e.name == "IPOC") {
      return read_u64_once(e, has_ipoc, out.ipoc);
    }
    return ParseError::none;  // an element the SEND list may add: skipped
  });
  if (r != ParseError::none) {
    return r;
  }
  return has_ipoc ? ParseError::none : ParseError::missing_ipoc;
}

ParseError parse_sen(std::string_view text, SenPacket& out) noexcept {
  out = SenPacket{};
  if (const ParseError e = check_size(text); e != ParseError::none) {
    return e;
  }
  Cursor c(text);
  Element root;
  if (const ParseError e = read_root(c, "Sen", root); e != ParseError::none) {
    return e;
  }
  const Attribute* type = find(root, "Type");
  if (type == nullptr) {
    return ParseError::missing_attribute;
  }
  if (type->value.size() > kMaxSenTypeBytes) {
    return ParseError::bad_syntax;
  }
  std::memcpy(out.type.data(), type->value.data(), type->value.size());
  out.type[type->value.size()] = '\0';
  bool has_ipoc = false;
  bool has_stop = false;
  const ParseError r = for_each_child(c, "Sen", [&](const Element& e) noexcept {
    if (e.name == "AK") {
      return read_six_once(e, out.has_ak, kAxisNames, out.ak_deg);
    }
    if (e.name == "IPOC") {
      return read_u64_once(e, has_ipoc, out.ipoc);
    }
    if (e.name == "Stop") {
      std::uint64_t v = 0;
      const ParseError stop_r = read_u64_once(e, has_stop, v);
      out.stop = v == 1;
      if (stop_r != ParseError::none) {
        return stop_r;
      }
      return v > 1 ? ParseError::bad_number : ParseError::none;
    }
    return ParseError::none;
  });
  if (r != ParseError::none) {
    return r;
  }
  return has_ipoc ? ParseError::none : ParseError::missing_ipoc;
}

namespace {

/// Appends to a fixed buffer; `ok` turns false once something did not fit.
class Writer {
 public:
  explicit Writer(std::span<char> out) noexcept : out_(out) {}
  void text(std::string_view s) noexcept {
    if (!ok_ || out_.size() - pos_ < s.size()) {
      ok_ = false;
      return;
    }
    std::memcpy(out_.data() + pos_, s.data(), s.size());
    pos_ += s.size();
  }
  void number(double v, int decimals) noexcept {
    if (!ok_ || !std::isfinite(v)) {
      ok_ = false;
      return;
    }
    const auto [end, ec] = std::to_chars(out_.data() + pos_, out_.data() + out_.size(), v,
                                         std::chars_format::fixed, decimals);
    if (ec != std::errc()) {
      ok_ = false;
      return;
    }
    pos_ = static_cast<std::size_t>(end - out_.data());
  }
  void integer(std::uint64_t v) noexcept {
    if (!ok_) {
      return;
    }
    const auto [end, ec] = std::to_chars(out_.data() + pos_, out_.data() + out_.size(), v);
    if (ec != std::errc()) {
      ok_ = false;
      return;
    }
    pos_ = static_cast<std::size_t>(end - out_.data());
  }
  void six(std::string_view element, const std::array<std::string_view, 6>& names, const Axes& v,
           int decimals) noexcept {
    text("<");
    text(element);
    for (std::size_t i = 0; i < 6; ++i) {
      text(" ");
      text(names[i]);
      text("=\"");
      number(v[i], decimals);
      text("\"");
    }
    text("/>");
  }
  [[nodiscard]] std::size_t length() const noexcept { return ok_ ? pos_ : 0; }

 private:
  std::span<char> out_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

bool valid_type(std::string_view type) noexcept {
  if (type.empty() || type.size() > kMaxSenTypeBytes) {
    return false;
  }
  for (const char ch : type) {
    if (!is_name_char(ch)) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::size_t write_sen(std::span<char> out, std::string_view type, const Axes& ak_deg,
                      std::uint64_t ipoc, bool stop) noexcept {
  if (!valid_type(type)) {
    return 0;
  }
  Writer w(out);
  w.text("<Sen Type=\"");
  w.text(type);
  w.text("\">");
  w.six("AK", kAxisNames, ak_deg, 4);
  w.text("<IPOC>");
  w.integer(ipoc);
  w.text("</IPOC>");
  if (stop) {
    w.text("<Stop>1</Stop>");
  }
  w.text("</Sen>");
  return w.length();
}

std::size_t write_rob(std::span<char> out, const RobPacket& p) noexcept {
  Writer w(out);
  w.text("<Rob TYPE=\"KUKA\">");
  if (p.has_rist)
    w.six("RIst", kFrameNames, p.rist, 4);
  if (p.has_rsol)
    w.six("RSol", kFrameNames, p.rsol, 4);
  if (p.has_aipos)
    w.six("AIPos", kAxisNames, p.aipos_deg, 4);
  if (p.has_aspos)
    w.six("ASPos", kAxisNames, p.aspos_deg, 4);
  if (p.has_delay) {
    w.text("<Delay D=\"");
    w.integer(p.delay);
    w.text("\"/>");
  }
  w.text("<IPOC>");
  w.integer(p.ipoc);
  w.text("</IPOC></Rob>");
  return w.length();
}

}  // namespace kr210::rsi
