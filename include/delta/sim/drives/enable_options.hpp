#pragma once
// The simulated drives' enabling and holding brakes as the tools take them on their command
// lines (delta-simdrive, delta-closedloop sim):
//   --axis-brakes          a holding brake on each drive's own axis (DriveParams::brake)
//   --enable-delay N:MS    drive N takes MS ms from the enable command to operation enabled
//   --brake-release N:MS   drive N's brake releases MS ms after its operation enabled
// Each N:MS option may be given more than once (one drive each), N a node id of the set.
#include <cstddef>
#include <string>
#include <vector>

#include "delta/sim/drives/drive_params.hpp"

namespace delta::sim::drives {

struct EnableOptions {
  bool axis_brakes = false;
  std::vector<std::string> enable_delay;   ///< "N:MS" each
  std::vector<std::string> brake_release;  ///< "N:MS" each, only with axis_brakes
};

/// Sets brake, enable_delay_s and brake_release_s of the `n` drives by node id. Returns an
/// empty string, or what is wrong (the option and the value) with nothing changed.
std::string apply_enable_options(const EnableOptions& o, DriveParams* params, std::size_t n);

}  // namespace delta::sim::drives
