#pragma once
// Helpers of the configuration tests: the shipped file's robot part with a node part
// appended, parsed from memory; the one-line message of the error it throws.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "delta/node/config.hpp"

namespace delta::node::test {

inline std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// The robot and model sections of the shipped file (everything before the node part).
inline std::string robot_part() {
  const std::string all = read_text(DELTA_CONFIG_YAML);
  const auto cut = all.find("# ---- the controller node");
  EXPECT_NE(cut, std::string::npos);
  return all.substr(0, cut);
}

inline const char* const kDrives =
    "drives:\n"
    "  - {node_id: 1, gear_ratio: 10}\n"
    "  - {node_id: 2, gear_ratio: 10}\n"
    "  - {node_id: 3, gear_ratio: 10}\n"
    "  - {node_id: 4, gear_ratio: 10}\n";

inline NodeConfig parse(const std::string& node_part) {
  return read_node_config(config::parse_string(robot_part() + node_part, "test.yaml"));
}

/// The message of the ConfigError parse() throws ("" if none).
inline std::string error_of(const std::string& node_part) {
  try {
    parse(node_part);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

/// 1-based line of the first occurrence of `needle` in `text`.
inline int line_of(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  EXPECT_NE(pos, std::string::npos) << needle;
  int line = 1;
  for (std::size_t i = 0; i < pos; ++i) line += text[i] == '\n';
  return line;
}

}  // namespace delta::node::test
