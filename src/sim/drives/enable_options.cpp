#include "delta/sim/drives/enable_options.hpp"

#include <charconv>
#include <cmath>
#include <vector>

namespace delta::sim::drives {

namespace {

/// "N:MS" with N 1..127 and MS 0..60000 (a decimal number) -> node and seconds.
bool parse_node_ms(const std::string& s, unsigned& node, double& seconds) {
  const auto colon = s.find(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == s.size()) return false;
  const char* b = s.data();
  const auto [p1, e1] = std::from_chars(b, b + colon, node);
  if (e1 != std::errc{} || p1 != b + colon || node < 1 || node > 127) return false;
  double ms = 0.0;
  const auto [p2, e2] = std::from_chars(b + colon + 1, b + s.size(), ms);
  if (e2 != std::errc{} || p2 != b + s.size() || !std::isfinite(ms) || ms < 0.0 || ms > 60000.0) return false;
  seconds = ms * 1e-3;
  return true;
}

}  // namespace

std::string apply_enable_options(const EnableOptions& o, DriveParams* params, std::size_t n) {
  if (!o.brake_release.empty() && !o.axis_brakes) return "--brake-release needs --axis-brakes";
  struct Set {
    std::size_t drive;
    double seconds;
    bool delay;
  };
  std::vector<Set> sets;
  auto collect = [&](const std::vector<std::string>& list, const char* opt, bool delay) -> std::string {
    for (const auto& s : list) {
      unsigned node = 0;
      double sec = 0.0;
      if (!parse_node_ms(s, node, sec)) return std::string(opt) + ": N:MS (node 1..127, 0..60000 ms), not '" + s + "'";
      std::size_t i = 0;
      while (i < n && params[i].node_id != node) ++i;
      if (i == n) return std::string(opt) + ": node " + std::to_string(node) + " is not one of the drives";
      sets.push_back({i, sec, delay});
    }
    return {};
  };
  std::string err = collect(o.enable_delay, "--enable-delay", true);
  if (err.empty()) err = collect(o.brake_release, "--brake-release", false);
  if (!err.empty()) return err;
  for (std::size_t i = 0; i < n; ++i) params[i].brake = o.axis_brakes;
  for (const Set& s : sets) (s.delay ? params[s.drive].enable_delay_s : params[s.drive].brake_release_s) = s.seconds;
  return {};
}

}  // namespace delta::sim::drives
