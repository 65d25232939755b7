// Fuzz target: the trajectory CSV reader (config/trajectory_csv.hpp).
//
// Any text either parses or throws a ConfigError "FILE:LINE: COLUMN: reason" (one
// line, naming the file). A parsed file satisfies the format's promises: every value
// finite, t strictly increasing, one line number per sample, line numbers increasing
// and past the header, derivatives zero when not given.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "delta/config/trajectory_csv.hpp"
#include "fuzz_input.hpp"

namespace {

bool finite(const delta::model::CartesianSample& s) {
  return std::isfinite(s.t) && s.p.allFinite() && s.pd.allFinite() && s.pdd.allFinite() &&
         std::isfinite(s.phi) && std::isfinite(s.phid) && std::isfinite(s.phidd);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return -1;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const delta::config::TrajectoryFile f = delta::config::parse_trajectory_csv(text, "fuzz.csv");
    FUZZ_CHECK(f.samples.size() == f.lines.size());
    int prev_line = 1;  // the header
    for (std::size_t i = 0; i < f.samples.size(); ++i) {
      const auto& s = f.samples[i];
      FUZZ_CHECK(finite(s));
      if (i > 0) FUZZ_CHECK(s.t > f.samples[i - 1].t);
      FUZZ_CHECK(f.lines[i] > prev_line);
      prev_line = f.lines[i];
      if (!f.has_derivatives) {
        FUZZ_CHECK(s.pd.isZero(0.0) && s.pdd.isZero(0.0) && s.phid == 0.0 && s.phidd == 0.0);
      }
    }
  } catch (const delta::config::ConfigError& e) {
    const std::string msg = e.what();
    FUZZ_CHECK(msg.find('\n') == std::string::npos);
    FUZZ_CHECK(msg.rfind("fuzz.csv", 0) == 0);
    FUZZ_CHECK(e.line() >= 0);
  }
  return 0;
}
