#include "delta/config/trajectory_csv.hpp"

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string_view>

#include "delta/config/atomic_file.hpp"
#include "delta/config/yaml.hpp"

namespace delta::config {
namespace {

// Column indices into a sample's 13 values.
enum Col : int { T, X, Y, Z, PHI, XD, YD, ZD, PHID, XDD, YDD, ZDD, PHIDD, NCOL };
constexpr std::array<std::string_view, NCOL> kNames = {
    "t", "x", "y", "z", "phi", "xd", "yd", "zd", "phid", "xdd", "ydd", "zdd", "phidd"};
constexpr int kRequired = 5;  // t, x, y, z, phi

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t c = line.find(',', start);
    if (c == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      return out;
    }
    out.push_back(trim(line.substr(start, c - start)));
    start = c + 1;
  }
}

std::string all_names() {
  std::string s;
  for (auto n : kNames) {
    if (!s.empty()) s += ',';
    s += n;
  }
  return s;
}

// PREFIX 'FIELD' SUFFIX, built by appending: a literal prepended to a temporary string
// (operator+(const char*, std::string&&)) makes GCC 12 at -O3 report a -Wrestrict overlap
// inside libstdc++ that cannot happen.
std::string quoted(const char* prefix, std::string_view field, const char* suffix) {
  std::string s(prefix);
  s += '\'';
  s.append(field);
  s += '\'';
  s += suffix;
  return s;
}

// Parses one field; returns an empty string on success, else the reason.
std::string parse_field(std::string_view f, double& v) {
  if (f.empty()) return "empty field (expected a number)";
  const char* b = f.data();
  const char* e = b + f.size();
  if (*b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v, std::chars_format::general);
  if (ec == std::errc::result_out_of_range) return quoted("", f, " overflows (expected a finite number)");
  if (ec != std::errc() || p != e || b == e) return quoted("malformed number ", f, " (expected a decimal number)");
  if (!std::isfinite(v)) return quoted("", f, " is not finite (expected a finite number)");
  return {};
}

}  // namespace

TrajectoryFile parse_trajectory_csv(const std::string& text, const std::string& name) {
  TrajectoryFile out;
  out.file = name;
  // Split into lines, dropping '\r' before '\n'.
  std::vector<std::string_view> lines;
  {
    std::string_view all(text);
    std::size_t start = 0;
    while (start < all.size()) {
      std::size_t nl = all.find('\n', start);
      if (nl == std::string_view::npos) nl = all.size();
      std::string_view l = all.substr(start, nl - start);
      if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
      lines.push_back(l);
      start = nl + 1;
    }
    while (!lines.empty() && trim(lines.back()).empty()) lines.pop_back();
  }
  if (lines.empty())
    throw ConfigError(name, 1, "", "empty file (expected a header line " + all_names() + ")");

  // Header.
  const auto header = split(lines[0]);
  std::array<int, NCOL> field_of{};  // field index of each column, -1 if absent
  field_of.fill(-1);
  for (std::size_t i = 0; i < header.size(); ++i) {
    const std::string_view h = header[i];
    int col = -1;
    for (int c = 0; c < NCOL; ++c) {
      if (kNames[c] == h) col = c;
    }
    if (col < 0) {
      const std::string label = h.empty() ? "column " + std::to_string(i + 1) : std::string(h);
      throw ConfigError(name, 1, label, "unknown column (expected " + all_names() + ")");
    }
    if (field_of[col] >= 0) throw ConfigError(name, 1, std::string(h), "duplicate column");
    field_of[col] = static_cast<int>(i);
  }
  for (int c = 0; c < kRequired; ++c) {
    if (field_of[c] < 0)
      throw ConfigError(name, 1, std::string(kNames[c]), "missing column (required: t,x,y,z,phi)");
  }
  int n_deriv = 0;
  for (int c = kRequired; c < NCOL; ++c) n_deriv += field_of[c] >= 0 ? 1 : 0;
  if (n_deriv != 0 && n_deriv != NCOL - kRequired) {
    for (int c = kRequired; c < NCOL; ++c) {
      if (field_of[c] < 0)
        throw ConfigError(name, 1, std::string(kNames[c]),
                          "missing column (derivative columns are all eight or none: "
                          "xd,yd,zd,phid,xdd,ydd,zdd,phidd)");
    }
  }
  out.has_derivatives = n_deriv != 0;

  // Rows.
  const std::size_t nfields = header.size();
  out.samples.reserve(lines.size() - 1);
  out.lines.reserve(lines.size() - 1);
  for (std::size_t li = 1; li < lines.size(); ++li) {
    const int line = static_cast<int>(li) + 1;
    if (trim(lines[li]).empty()) throw ConfigError(name, line, "", "empty line (expected a row)");
    const auto f = split(lines[li]);
    if (f.size() != nfields)
      throw ConfigError(name, line, "",
                        std::to_string(f.size()) + " fields (expected " +
                            std::to_string(nfields) + " as in the header)");
    std::array<double, NCOL> v{};
    for (int c = 0; c < NCOL; ++c) {
      if (field_of[c] < 0) continue;
      const std::string why = parse_field(f[static_cast<std::size_t>(field_of[c])], v[c]);
      if (!why.empty()) throw ConfigError(name, line, std::string(kNames[c]), why);
    }
    if (!out.samples.empty() && !(v[T] > out.samples.back().t)) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "time %.17g not after %.17g on line %d", v[T],
                    out.samples.back().t, out.lines.back());
      throw ConfigError(name, line, "t", std::string(buf) + " (expected strictly increasing)");
    }
    model::CartesianSample s;
    s.t = v[T];
    s.p = model::Vec3(v[X], v[Y], v[Z]);
    s.phi = v[PHI];
    s.pd = model::Vec3(v[XD], v[YD], v[ZD]);
    s.phid = v[PHID];
    s.pdd = model::Vec3(v[XDD], v[YDD], v[ZDD]);
    s.phidd = v[PHIDD];
    out.samples.push_back(s);
    out.lines.push_back(line);
  }
  if (out.samples.empty())
    throw ConfigError(name, 1, "", "no rows after the header (expected at least one sample)");
  return out;
}

TrajectoryFile read_trajectory_csv(const std::string& path) {
  return parse_trajectory_csv(read_file_text(path), path);
}

bool write_trajectory_csv(const std::string& path, const std::vector<model::CartesianSample>& s,
                          bool with_derivatives) {
  AtomicFile f;
  if (!f.open(path)) return false;
  std::FILE* o = f.stream();
  std::fputs(with_derivatives ? "t,x,y,z,phi,xd,yd,zd,phid,xdd,ydd,zdd,phidd\n" : "t,x,y,z,phi\n", o);
  for (const auto& r : s) {
    std::fprintf(o, "%.17g,%.17g,%.17g,%.17g,%.17g", r.t, r.p.x(), r.p.y(), r.p.z(), r.phi);
    if (with_derivatives)
      std::fprintf(o, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", r.pd.x(), r.pd.y(),
                   r.pd.z(), r.phid, r.pdd.x(), r.pdd.y(), r.pdd.z(), r.phidd);
    std::fputc('\n', o);
  }
  return f.commit();
}

}  // namespace delta::config
