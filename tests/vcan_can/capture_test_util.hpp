#pragma once
// What the delta-capture tests share: the layout of tests/vcan_can/can.yaml (DELTA_CAN_YAML,
// defined by each test target), analysis of hand-written candump text, and a look for a
// violation by a part of its message.
#include <sstream>
#include <string>

#include "capture.hpp"

namespace delta::capture::test_util {

inline const Layout& layout() {
  static const Layout L = layout_from(delta::node::load_node_config(DELTA_CAN_YAML));
  return L;
}

inline Result run(const std::string& text, const Expect& x = {}) {
  std::istringstream in(text);
  return analyze(in, layout(), x);
}

inline bool has(const Result& r, const std::string& part) {
  for (const auto& v : r.violations)
    if (v.find(part) != std::string::npos) return true;
  return false;
}

}  // namespace delta::capture::test_util
