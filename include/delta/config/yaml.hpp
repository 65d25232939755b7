#pragma once
// A small schema helper over yaml-cpp: typed, range-checked reads of a YAML file
// with errors that name the file, the line and the key path.
//
// Every error is a ConfigError whose what() is ONE line:
//     FILE:LINE: KEY.PATH: reason (expected ...)
// Malformed YAML reports FILE:LINE:COL. Line and column are 1-based.
//
// Load time only: this code allocates and throws; never call it from the cycle.
//
// Typical use, one function per section (each layer reads its own section):
//
//     const config::Node root = config::load_file(path);
//     const config::Node g = root.map("robot").map("geometry");
//     g.only_keys({"r_a", "l_a", "theta_deg"});          // refuse unknown keys
//     double r_a = g.get<double>("r_a", config::Range::positive());
//     auto th    = g.get_array<double, 3>("theta_deg");
//     int  n     = g.get_or<int>("count", 4, config::Range::between(1, 8));
//     Mode m     = g.get_enum<Mode>("mode", {{"csp", Mode::Csp}, {"cst", Mode::Cst}});
//
// Scalars are strict: numbers must be plain (unquoted) YAML numbers and finite,
// booleans are true/false, an empty value ("key:") counts as missing. Block and flow
// style are the same to this code.
#include <yaml-cpp/yaml.h>

#include <array>
#include <cstddef>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace delta::config {

/// A configuration error. what() is the one-line message; the parts are kept too.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, int line, std::string key, std::string reason);
  /// An error with a preformatted one-line message (e.g. a file that cannot be read).
  ConfigError(std::string file, int line, std::string key, std::string reason,
              std::string message);

  const std::string& file() const { return file_; }
  int line() const { return line_; }              ///< 1-based, 0 if unknown
  const std::string& key() const { return key_; }  ///< key path or column, may be empty
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
  std::string reason_;
};

/// Formats "FILE:LINE: KEY: reason" (parts left out when empty / 0).
std::string format_error(const std::string& file, int line, const std::string& key,
                         const std::string& reason);

/// A closed/open interval for numeric checks. Default: any finite value.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;  ///< true: lo itself is excluded
  bool hi_open = false;  ///< true: hi itself is excluded

  static Range any() { return {}; }
  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  static Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false, false}; }
  static Range at_least(double v) { return {v, std::numeric_limits<double>::infinity(), false, false}; }
  static Range above(double v) { return {v, std::numeric_limits<double>::infinity(), true, false}; }
  static Range at_most(double v) { return {-std::numeric_limits<double>::infinity(), v, false, false}; }
  static Range between(double a, double b) { return {a, b, false, false}; }

  bool contains(double v) const;
  /// Human readable, e.g. "> 0", "in [1, 8]", "any finite number".
  std::string describe() const;
};

/// One entry of an enum table: the spelling in the file and the value.
template <class E>
using EnumEntry = std::pair<std::string_view, E>;

/// A view of one YAML node together with its file name and key path.
/// Cheap to copy (yaml-cpp nodes are shared handles).
class Node {
 public:
  /// `fallback_line` (1-based) is used when yaml-cpp has no position for the node
  /// (an empty value): the line of its key.
  Node(YAML::Node node, std::shared_ptr<const std::string> file, std::string path,
       int fallback_line = 0);

  const std::string& file() const { return *file_; }
  /// Key path, e.g. "robot.geometry.theta_deg[1]"; "" for the document root.
  const std::string& path() const { return path_; }
  /// 1-based line of this node in the file (0 if unknown).
  int line() const;
  const YAML::Node& yaml() const { return node_; }

  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  bool is_scalar() const { return node_.IsScalar(); }
  bool is_null() const { return !node_.IsDefined() || node_.IsNull(); }

  /// Path of a child key of this node ("a.b" + "c" -> "a.b.c").
  std::string child_path(std::string_view key) const;

  // ---- mappings --------------------------------------------------------------------
  /// True if this mapping has `key` with a non-empty value.
  bool has(std::string_view key) const;
  /// The child `key` (any kind); error if missing or empty.
  Node at(std::string_view key) const;
  /// The child `key` if present and not empty.
  std::optional<Node> find(std::string_view key) const;
  /// The child `key`, which must be a mapping.
  Node map(std::string_view key) const;
  /// The child `key` if present; it must then be a mapping.
  std::optional<Node> find_map(std::string_view key) const;
  /// Refuses keys not in `allowed` and duplicate keys; this node must be a mapping.
  void only_keys(std::initializer_list<std::string_view> allowed) const;
  void only_keys(const std::vector<std::string_view>& allowed) const;
  /// Keys of this mapping in file order (error if not a mapping).
  std::vector<std::string> keys() const;

  // ---- sequences -------------------------------------------------------------------
  std::size_t size() const;  ///< elements of a sequence (error if not a sequence)
  Node operator[](std::size_t i) const;  ///< element i of a sequence, path "key[i]"

  // ---- this node as a value --------------------------------------------------------
  /// Converts this scalar: T is double, float, int, long, unsigned, bool or std::string.
  template <class T>
  T as() const;
  template <class T>
  T as(const Range& r) const;
  /// A sequence of exactly N values.
  template <class T, std::size_t N>
  std::array<T, N> as_array(const Range& r = Range{}) const;
  /// A sequence of any length (within [min_len, max_len]).
  template <class T>
  std::vector<T> as_vector(const Range& r = Range{}, std::size_t min_len = 0,
                           std::size_t max_len = std::numeric_limits<std::size_t>::max()) const;
  /// A string from a fixed table of spellings, e.g. {{"csp", Mode::Csp}, ...}.
  template <class E>
  E as_enum(std::initializer_list<EnumEntry<E>> table) const;

  // ---- child values (required, or optional with a default) -------------------------
  template <class T>
  T get(std::string_view key) const { return at(key).as<T>(); }
  template <class T>
  T get(std::string_view key, const Range& r) const { return at(key).as<T>(r); }
  template <class T>
  T get_or(std::string_view key, T fallback) const {
    auto n = find(key);
    return n ? n->as<T>() : fallback;
  }
  template <class T>
  T get_or(std::string_view key, T fallback, const Range& r) const {
    auto n = find(key);
    return n ? n->as<T>(r) : fallback;
  }
  template <class T>
  std::optional<T> get_opt(std::string_view key, const Range& r = Range{}) const {
    auto n = find(key);
    if (!n) return std::nullopt;
    return n->as<T>(r);
  }
  template <class T, std::size_t N>
  std::array<T, N> get_array(std::string_view key, const Range& r = Range{}) const {
    return at(key).as_array<T, N>(r);
  }
  template <class E>
  E get_enum(std::string_view key, std::initializer_list<EnumEntry<E>> table) const {
    return at(key).as_enum<E>(table);
  }
  template <class E>
  E get_enum_or(std::string_view key, E fallback, std::initializer_list<EnumEntry<E>> table) const {
    auto n = find(key);
    return n ? n->as_enum<E>(table) : fallback;
  }

  // ---- errors ----------------------------------------------------------------------
  /// Throws a ConfigError at this node: "FILE:LINE: PATH: reason".
  [[noreturn]] void fail(const std::string& reason) const;
  /// Throws a ConfigError for child `key` (at the child's line if present, else here).
  [[noreturn]] void fail_key(std::string_view key, const std::string& reason) const;
  /// Line of the node at a relative key path such as "geometry.theta_deg[2]"; falls
  /// back to the deepest node that exists on the way (never fails).
  int line_of(std::string_view relative_path) const;

 private:
  std::string kind() const;  // "a mapping", "a sequence", "a string", ...
  void require_map() const;
  void require_scalar(const char* expected) const;
  double as_number(const char* expected) const;
  struct Entry;  // a key node and its value node
  std::optional<Entry> lookup(std::string_view key) const;

  YAML::Node node_;
  std::shared_ptr<const std::string> file_;
  std::string path_;
  int fallback_line_ = 0;
};

/// Loads and parses a YAML file whose root must be a mapping. Errors: cannot read,
/// malformed YAML (FILE:LINE:COL), empty document, root not a mapping.
/// The whole of a file as text; a ConfigError "PATH:0: cannot read: ..." if it is a
/// directory, missing, unreadable or fails while reading. Load time only.
std::string read_file_text(const std::string& path);

Node load_file(const std::string& path);
/// Parses YAML text; `name` stands for the file name in messages (tests, embedded text).
Node parse_string(const std::string& text, const std::string& name);

// ---- template definitions -------------------------------------------------------------

template <>
double Node::as<double>() const;
template <>
float Node::as<float>() const;
template <>
int Node::as<int>() const;
template <>
long Node::as<long>() const;
template <>
unsigned Node::as<unsigned>() const;
template <>
bool Node::as<bool>() const;
template <>
std::string Node::as<std::string>() const;

template <class T>
T Node::as(const Range& r) const {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>,
                "range checks apply to numbers");
  const T v = as<T>();
  if (!r.contains(static_cast<double>(v)))
    fail(node_.Scalar() + " out of range (expected " + r.describe() + ")");
  return v;
}

template <class T, std::size_t N>
std::array<T, N> Node::as_array(const Range& r) const {
  if (!is_sequence() || size() != N)
    fail("got " + kind() + " (expected a sequence of " + std::to_string(N) + " values)");
  std::array<T, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>)
      out[i] = (*this)[i].template as<T>(r);
    else
      out[i] = (*this)[i].template as<T>();
  }
  return out;
}

template <class T>
std::vector<T> Node::as_vector(const Range& r, std::size_t min_len, std::size_t max_len) const {
  if (!is_sequence()) fail("got " + kind() + " (expected a sequence)");
  const std::size_t n = size();
  if (n < min_len || n > max_len)
    fail("sequence of " + std::to_string(n) + " values (expected " + std::to_string(min_len) +
         " to " + std::to_string(max_len) + ")");
  std::vector<T> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>)
      out.push_back((*this)[i].template as<T>(r));
    else
      out.push_back((*this)[i].template as<T>());
  }
  return out;
}

template <class E>
E Node::as_enum(std::initializer_list<EnumEntry<E>> table) const {
  std::string expected = "one of:";
  for (const auto& e : table) {
    expected += ' ';
    expected += e.first;
  }
  if (!is_scalar()) fail("got " + kind() + " (expected " + expected + ")");
  const std::string s = node_.Scalar();
  for (const auto& e : table) {
    if (s == e.first) return e.second;
  }
  fail("unknown value '" + s + "' (expected " + expected + ")");
}

}  // namespace delta::config
