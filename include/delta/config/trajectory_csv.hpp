#pragma once
// Trajectory CSV files: Cartesian poses of the platform (and the fourth axis) over time.
//
// Format (SI units: s, m, rad and their time derivatives):
//   - the first line is a header naming the columns; columns may come in any order and
//     are matched by name (exact, case-sensitive; spaces around names are ignored);
//   - required: t, x, y, z, phi;
//   - optional, all eight or none: xd, yd, zd, phid, xdd, ydd, zdd, phidd;
//   - any other column name, or a repeated one, is refused;
//   - then one row per sample, comma separated, as many fields as the header; each a
//     finite decimal number (spaces around it are ignored); t strictly increasing;
//   - '\r\n' line ends are accepted; empty lines at the end of the file are ignored,
//     elsewhere they are an error.
// Errors are ConfigError "FILE:LINE: COLUMN: reason" (line 1 is the header).
//
// Load time only (allocates, throws).
#include <string>
#include <string_view>
#include <vector>

#include "delta/config/yaml.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::config {

struct TrajectoryFile {
  std::string file;
  std::vector<model::CartesianSample> samples;  ///< derivatives zero if !has_derivatives
  std::vector<int> lines;                       ///< 1-based file line of each sample
  bool has_derivatives = false;                 ///< the eight derivative columns were given
};

/// Reads a trajectory CSV file (throws ConfigError).
TrajectoryFile read_trajectory_csv(const std::string& path);
/// The same, from text; `name` stands for the file name in messages.
TrajectoryFile parse_trajectory_csv(const std::string& text, const std::string& name);

/// Writes samples as CSV with %.17g: columns t,x,y,z,phi and, if with_derivatives, the
/// eight derivative columns. Returns false on an I/O error (errno set).
bool write_trajectory_csv(const std::string& path, const std::vector<model::CartesianSample>& s,
                          bool with_derivatives);

/// The fields of one line of delimited text between the separators `sep`, as they stand
/// (no trimming, nothing dropped): n separators give n + 1 fields, an empty line one
/// empty field. For option values and CSV lines read by the tools.
inline std::vector<std::string> split_fields(std::string_view line, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (std::size_t c = line.find(sep); c != std::string_view::npos; c = line.find(sep, start)) {
    out.emplace_back(line.substr(start, c - start));
    start = c + 1;
  }
  out.emplace_back(line.substr(start));
  return out;
}

}  // namespace delta::config
