// Fuzz target: the YAML configuration loader (config/yaml.hpp, config/robot.hpp).
//
// The input is the text of a configuration file. It is parsed as a document, the
// robot/model reader runs on it, and every node of the tree is read through the typed
// getters of the schema helper. The contract under test: any text either loads or
// throws a ConfigError with a one-line message naming the file; no other exception,
// no crash, no leak, no undefined behaviour. A loaded robot has finite, validated
// parameters.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "delta/config/robot.hpp"
#include "delta/config/yaml.hpp"
#include "fuzz_input.hpp"

namespace {

using delta::config::ConfigError;
using delta::config::Node;

constexpr const char* kName = "fuzz.yaml";

void check_message(const ConfigError& e) {
  const std::string msg = e.what();
  FUZZ_CHECK(msg.find('\n') == std::string::npos);  // one line
  FUZZ_CHECK(msg.rfind(kName, 0) == 0);             // names the file first
}

// Reads one node in every way the schema helper offers; each read either succeeds or
// throws ConfigError. Depth- and visit-limited: aliases make the tree a graph whose
// unfolding grows exponentially (a0: &a [1,2], a1: &b [*a,*a,*a], ...), so the walk
// reads at most kMaxVisits nodes per input.
constexpr int kMaxVisits = 4096;
int g_visits = 0;

void walk(const Node& n, int depth) {
  if (depth > 16 || ++g_visits > kMaxVisits) return;
  try { (void)n.line(); } catch (const ConfigError& e) { check_message(e); }
  if (n.is_scalar()) {
    try { const double v = n.as<double>(); FUZZ_CHECK(std::isfinite(v)); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as<float>(); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as<int>(); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as<long>(); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as<unsigned>(); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as<bool>(); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as<std::string>(); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as<double>(delta::config::Range::positive()); } catch (const ConfigError& e) { check_message(e); }
    enum class E { A, B };
    try { (void)n.as_enum<E>({{"a", E::A}, {"b", E::B}}); } catch (const ConfigError& e) { check_message(e); }
    return;
  }
  if (n.is_sequence()) {
    try { (void)n.as_array<double, 3>(); } catch (const ConfigError& e) { check_message(e); }
    try { (void)n.as_vector<int>(delta::config::Range::any(), 0, 8); } catch (const ConfigError& e) { check_message(e); }
    std::size_t size = 0;
    try { size = n.size(); } catch (const ConfigError& e) { check_message(e); }
    for (std::size_t i = 0; i < size && i < 64; ++i) walk(n[i], depth + 1);
    return;
  }
  if (n.is_map()) {
    try { n.only_keys({"robot", "model", "geometry", "inertia", "gravity", "reduction"}); } catch (const ConfigError& e) { check_message(e); }
    std::vector<std::string> keys;
    try { keys = n.keys(); } catch (const ConfigError& e) { check_message(e); }
    for (std::size_t i = 0; i < keys.size() && i < 64; ++i) {
      try {
        if (n.has(keys[i])) walk(n.at(keys[i]), depth + 1);
        (void)n.line_of(keys[i] + ".x[1]");
      } catch (const ConfigError& e) {
        check_message(e);
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return -1;  // configuration files are small; keep runs fast
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Node root = delta::config::parse_string(text, kName);
    FUZZ_CHECK(root.is_map());
    g_visits = 0;
    walk(root, 0);
    try {
      const delta::config::RobotConfig rc = delta::config::read_robot_config(root);
      const auto& p = rc.params;
      // A loaded robot is validated: finite derived quantities, non-negative masses.
      FUZZ_CHECK(std::isfinite(p.r) && std::isfinite(p.m_BC1) && std::isfinite(p.m_BC2));
      FUZZ_CHECK(std::isfinite(p.Theta_AB) && p.m_BC2 >= 0.0 && p.Theta_AB >= 0.0);
      FUZZ_CHECK(static_cast<int>(rc.reduction) >= 0 && static_cast<int>(rc.reduction) <= 3);
    } catch (const ConfigError& e) {
      check_message(e);
    }
  } catch (const ConfigError& e) {
    check_message(e);
  }
  return 0;
}
