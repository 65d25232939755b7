#include "delta/config/yaml.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

namespace delta::config {

// ---- errors ---------------------------------------------------------------------------

std::string format_error(const std::string& file, int line, const std::string& key,
                         const std::string& reason) {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line);
  s += ": ";
  if (!key.empty()) s += key + ": ";
  s += reason;
  return s;
}

namespace {
// One line: newlines from yaml-cpp messages or odd input become spaces.
std::string one_line(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}
}  // namespace

ConfigError::ConfigError(std::string file, int line, std::string key, std::string reason)
    : std::runtime_error(one_line(format_error(file, line, key, reason))),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      reason_(std::move(reason)) {}

ConfigError::ConfigError(std::string file, int line, std::string key, std::string reason,
                         std::string message)
    : std::runtime_error(one_line(std::move(message))),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      reason_(std::move(reason)) {}

// ---- ranges ---------------------------------------------------------------------------

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

namespace {
std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}
}  // namespace

std::string Range::describe() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (!has_lo && !has_hi) return "any finite number";
  if (has_lo && !has_hi) return (lo_open ? "> " : ">= ") + num(lo);
  if (!has_lo && has_hi) return (hi_open ? "< " : "<= ") + num(hi);
  return std::string("in ") + (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) +
         (hi_open ? ")" : "]");
}

// ---- scalars --------------------------------------------------------------------------

namespace {

// A quoted scalar ('..' or "..") carries the non-specific tag "!": it is a string.
bool is_quoted(const YAML::Node& n) { return n.Tag() == "!"; }

bool is_special_float(const std::string& s) {
  static const char* const k[] = {".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF",
                                  "-.inf", "-.Inf", "-.INF", ".nan", ".NaN", ".NAN"};
  for (const char* x : k) {
    if (s == x) return true;
  }
  return false;
}

// Strict decimal number: the whole text must be consumed.
bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+') ++b;
  if (b == e) return false;
  // from_chars would accept "inf"/"nan": only digits, '.', '-' may start a number.
  if (!(std::isdigit(static_cast<unsigned char>(*b)) || *b == '.' || *b == '-')) return false;
  auto [p, ec] = std::from_chars(b, e, v, std::chars_format::general);
  return ec == std::errc() && p == e && std::isfinite(v);
}

bool parse_long(const std::string& s, long& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v, 10);
  return ec == std::errc() && p == e && b != e;
}

bool is_bool_text(const std::string& s, bool& v) {
  if (s == "true" || s == "True" || s == "TRUE") {
    v = true;
    return true;
  }
  if (s == "false" || s == "False" || s == "FALSE") {
    v = false;
    return true;
  }
  return false;
}

}  // namespace

// ---- Node -----------------------------------------------------------------------------

struct Node::Entry {
  YAML::Node key;
  YAML::Node value;
};

Node::Node(YAML::Node node, std::shared_ptr<const std::string> file, std::string path,
           int fallback_line)
    : node_(std::move(node)),
      file_(std::move(file)),
      path_(std::move(path)),
      fallback_line_(fallback_line) {}

int Node::line() const {
  if (node_.IsDefined()) {
    const YAML::Mark m = node_.Mark();
    if (!m.is_null() && m.line >= 0) return m.line + 1;
  }
  return fallback_line_;
}

std::string Node::child_path(std::string_view key) const {
  if (path_.empty()) return std::string(key);
  return path_ + "." + std::string(key);
}

std::string Node::kind() const {
  if (!node_.IsDefined() || node_.IsNull()) return "an empty value";
  if (node_.IsMap()) return "a mapping";
  if (node_.IsSequence()) return "a sequence";
  const std::string& s = node_.Scalar();
  if (is_quoted(node_)) return "a string '" + s + "'";
  double d = 0.0;
  bool b = false;
  if (parse_double(s, d)) return "a number " + s;
  if (is_special_float(s)) return "a non-finite number " + s;
  if (is_bool_text(s, b)) return "a boolean " + s;
  return "a string '" + s + "'";
}

void Node::fail(const std::string& reason) const {
  throw ConfigError(*file_, line(), path_.empty() ? "(root)" : path_, reason);
}

void Node::fail_key(std::string_view key, const std::string& reason) const {
  if (auto child = find(key)) child->fail(reason);
  const std::string k(key);
  throw ConfigError(*file_, line(), path_.empty() ? k : path_ + "." + k, reason);
}

void Node::require_map() const {
  if (!node_.IsMap()) fail("got " + kind() + " (expected a mapping)");
}

void Node::require_scalar(const char* expected) const {
  if (!node_.IsScalar() || is_quoted(node_))
    fail("got " + kind() + " (expected " + expected + ")");
}

std::optional<Node::Entry> Node::lookup(std::string_view key) const {
  require_map();
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) return Entry{it->first, it->second};
  }
  return std::nullopt;
}

bool Node::has(std::string_view key) const {
  auto e = lookup(key);
  return e && e->value.IsDefined() && !e->value.IsNull();
}

std::optional<Node> Node::find(std::string_view key) const {
  auto e = lookup(key);
  if (!e || !e->value.IsDefined() || e->value.IsNull()) return std::nullopt;
  return Node(e->value, file_, child_path(key), e->key.Mark().line + 1);
}

Node Node::at(std::string_view key) const {
  auto e = lookup(key);
  if (!e) throw ConfigError(*file_, line(), child_path(key), "missing key");
  if (!e->value.IsDefined() || e->value.IsNull())
    throw ConfigError(*file_, e->key.Mark().line + 1, child_path(key), "empty value");
  return Node(e->value, file_, child_path(key), e->key.Mark().line + 1);
}

Node Node::map(std::string_view key) const {
  Node n = at(key);
  n.require_map();
  return n;
}

std::optional<Node> Node::find_map(std::string_view key) const {
  auto n = find(key);
  if (n) n->require_map();
  return n;
}

void Node::only_keys(std::initializer_list<std::string_view> allowed) const {
  only_keys(std::vector<std::string_view>(allowed));
}

void Node::only_keys(const std::vector<std::string_view>& allowed) const {
  require_map();
  std::set<std::string, std::less<>> seen;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const int key_line = it->first.Mark().line + 1;
    if (!it->first.IsScalar())
      throw ConfigError(*file_, key_line, path_.empty() ? "(root)" : path_,
                        "a key must be a plain name");
    const std::string k = it->first.Scalar();
    bool ok = false;
    for (auto a : allowed) ok = ok || (a == k);
    if (!ok) {
      std::string exp = "expected one of:";
      for (auto a : allowed) {
        exp += ' ';
        exp += a;
      }
      throw ConfigError(*file_, key_line, child_path(k), "unknown key (" + exp + ")");
    }
    if (!seen.insert(k).second)
      throw ConfigError(*file_, key_line, child_path(k), "duplicate key");
  }
}

std::vector<std::string> Node::keys() const {
  require_map();
  std::vector<std::string> out;
  for (auto it = node_.begin(); it != node_.end(); ++it) out.push_back(it->first.Scalar());
  return out;
}

std::size_t Node::size() const {
  if (!node_.IsSequence()) fail("got " + kind() + " (expected a sequence)");
  return node_.size();
}

Node Node::operator[](std::size_t i) const {
  if (!node_.IsSequence()) fail("got " + kind() + " (expected a sequence)");
  if (i >= node_.size())
    fail("has " + std::to_string(node_.size()) + " elements (expected at least " +
         std::to_string(i + 1) + ")");
  return Node(node_[i], file_, path_ + "[" + std::to_string(i) + "]", line());
}

double Node::as_number(const char* expected) const {
  require_scalar(expected);
  double v = 0.0;
  if (!parse_double(node_.Scalar(), v)) {
    if (is_special_float(node_.Scalar()))
      fail("got " + kind() + " (expected a finite number)");
    fail("got " + kind() + " (expected " + expected + ")");
  }
  return v;
}

template <>
double Node::as<double>() const {
  return as_number("a number");
}

template <>
float Node::as<float>() const {
  const double v = as_number("a number");
  if (std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max()))
    fail(node_.Scalar() + " out of range (expected a single precision number)");
  return static_cast<float>(v);
}

template <>
long Node::as<long>() const {
  require_scalar("an integer");
  long v = 0;
  if (!parse_long(node_.Scalar(), v)) fail("got " + kind() + " (expected an integer)");
  return v;
}

template <>
int Node::as<int>() const {
  const long v = as<long>();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    fail(node_.Scalar() + " out of range (expected a 32-bit integer)");
  return static_cast<int>(v);
}

template <>
unsigned Node::as<unsigned>() const {
  const long v = as<long>();
  if (v < 0 || v > static_cast<long>(std::numeric_limits<unsigned>::max()))
    fail(node_.Scalar() + " out of range (expected an integer >= 0)");
  return static_cast<unsigned>(v);
}

template <>
bool Node::as<bool>() const {
  require_scalar("true or false");
  bool b = false;
  if (!is_bool_text(node_.Scalar(), b)) fail("got " + kind() + " (expected true or false)");
  return b;
}

template <>
std::string Node::as<std::string>() const {
  if (!node_.IsScalar()) fail("got " + kind() + " (expected a string)");
  return node_.Scalar();
}

int Node::line_of(std::string_view relative_path) const {
  YAML::Node cur = node_;
  int best = line();
  std::size_t pos = 0;
  while (pos < relative_path.size()) {
    // one segment: name, optionally followed by [i][j]...
    std::size_t end = relative_path.find('.', pos);
    if (end == std::string_view::npos) end = relative_path.size();
    std::string_view seg = relative_path.substr(pos, end - pos);
    pos = end + 1;
    const std::size_t br = seg.find('[');
    const std::string_view name = seg.substr(0, br);
    if (!name.empty()) {
      if (!cur.IsMap()) return best;
      bool found = false;
      for (auto it = cur.begin(); it != cur.end(); ++it) {
        if (it->first.IsScalar() && it->first.Scalar() == name) {
          best = it->first.Mark().line + 1;
          cur.reset(it->second);
          found = true;
          break;
        }
      }
      if (!found) return best;
    }
    std::size_t b = br;
    while (b != std::string_view::npos && b < seg.size()) {
      const std::size_t close = seg.find(']', b);
      if (close == std::string_view::npos) return best;
      std::size_t idx = 0;
      const auto idx_text = seg.substr(b + 1, close - b - 1);
      auto [p, ec] = std::from_chars(idx_text.data(), idx_text.data() + idx_text.size(), idx);
      if (ec != std::errc() || !cur.IsSequence() || idx >= cur.size()) return best;
      YAML::Node next = cur[idx];
      cur.reset(next);
      if (!cur.Mark().is_null()) best = cur.Mark().line + 1;
      b = close + 1;
      if (b < seg.size() && seg[b] != '[') return best;
    }
  }
  return best;
}

// ---- loading --------------------------------------------------------------------------

namespace {

Node parse(const std::string& text, const std::string& name) {
  auto file = std::make_shared<const std::string>(name);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    const int line = e.mark.is_null() ? 0 : e.mark.line + 1;
    const int col = e.mark.is_null() ? 0 : e.mark.column + 1;
    std::string msg = name;
    if (line > 0) msg += ":" + std::to_string(line) + ":" + std::to_string(col);
    msg += ": malformed YAML: " + e.msg;
    throw ConfigError(name, line, "", "malformed YAML: " + e.msg, msg);
  }
  Node n(root, file, "", 1);
  if (!root.IsDefined() || root.IsNull())
    throw ConfigError(name, 1, "(root)", "empty document (expected a mapping)");
  if (!root.IsMap()) n.fail("got a " + std::string(root.IsSequence() ? "sequence" : "scalar") +
                            " (expected a mapping)");
  return n;
}

}  // namespace

Node parse_string(const std::string& text, const std::string& name) { return parse(text, name); }

std::string read_file_text(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path, 0, "", "cannot read: is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw ConfigError(path, 0, "", std::string("cannot read: ") + std::strerror(err));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path, 0, "", "cannot read: I/O error");
  return ss.str();
}

Node load_file(const std::string& path) { return parse(read_file_text(path), path); }

}  // namespace delta::config
