// robot:/model: sections -> validated model::Params, with errors at the right line.
#include <gtest/gtest.h>

#include <string>

#include "delta/config/robot.hpp"

using delta::config::ConfigError;
using delta::config::parse_string;
using delta::config::read_robot_config;
using delta::model::Reduction;

namespace {

// The example, flow style, one key per known line.
std::string flow_config(const std::string& geometry_extra = "", const std::string& tail = "") {
  return "robot:\n"                                                                   // 1
         "  geometry: {r_a: 0.200, r_b: 0.045, l_a: 0.350, l_b: 0.8899,\n"            // 2
         "             theta_deg: [0, 120, 240], l_TP: 0.030, l_TO: 0.0" +
         geometry_extra + "}\n"                                                       // 3
         "  inertia:  {m_P: 0.13107, payload: 0.0, m_BC: 0.071477, Theta_BC: 0.0065928,\n"  // 4
         "             m_T: 0.42140, Theta_T: 0.020445, Theta_Tphi: 0.0007144,\n"     // 5
         "             m_AB: 0.9109892, l_AB: 0.1069968, Theta_motor: 0.0}\n"         // 6
         "  gravity: 9.81\n"                                                          // 7
         "model:\n"                                                                   // 8
         "  reduction: 2\n" +                                                         // 9
         tail;
}

std::string error_of(const std::string& text) {
  try {
    read_robot_config(parse_string(text, "r.yaml"));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

}  // namespace

TEST(ConfigRobot, FlowStyleMatchesDefaults) {
  const auto rc = read_robot_config(parse_string(flow_config(), "r.yaml"));
  const auto def = delta::model::default_params();
  EXPECT_EQ(rc.reduction, Reduction::NoRodMass);
  EXPECT_EQ(rc.params.raw.geometry.l_b, def.raw.geometry.l_b);
  EXPECT_EQ(rc.params.raw.geometry.theta_deg, def.raw.geometry.theta_deg);
  EXPECT_EQ(rc.params.raw.inertia.m_AB, def.raw.inertia.m_AB);
  EXPECT_EQ(rc.params.raw.inertia.Theta_Tphi, def.raw.inertia.Theta_Tphi);
  // derived masses computed from the file's values (eqs. 27, 28 as corrected)
  const double m_BC2 = 4.0 * 0.0065928 / (0.8899 * 0.8899);
  EXPECT_DOUBLE_EQ(rc.params.m_BC2, m_BC2);
  EXPECT_DOUBLE_EQ(rc.params.m_BC1, 2.0 * 0.071477 - 2.0 * m_BC2);
  EXPECT_DOUBLE_EQ(rc.params.Theta_AB, 0.9109892 * 0.1069968 * 0.1069968);
  EXPECT_EQ(rc.file, "r.yaml");
}

TEST(ConfigRobot, ShippedFileLoadsInBlockStyle) {
  const auto rc = delta::config::load_robot_config(DELTA_SOURCE_DIR "/config/delta.yaml");
  const auto def = delta::model::default_params();
  EXPECT_EQ(rc.reduction, Reduction::Full);
  EXPECT_EQ(rc.params.raw.geometry.r_a, def.raw.geometry.r_a);
  EXPECT_EQ(rc.params.raw.geometry.l_TP, def.raw.geometry.l_TP);
  EXPECT_EQ(rc.params.raw.inertia.m_T, def.raw.inertia.m_T);
  EXPECT_EQ(rc.params.raw.gravity, 9.81);
  EXPECT_EQ(rc.params.m_BC1, def.m_BC1);
  EXPECT_EQ(rc.params.Theta_AB, def.Theta_AB);
}

TEST(ConfigRobot, OptionalKeysTakeDefaults) {
  std::string t = flow_config();
  t = replace(t, "payload: 0.0, ", "");
  t = replace(t, ", Theta_motor: 0.0", "");
  t = replace(t, "  gravity: 9.81\n", "");
  t = replace(t, "model:\n  reduction: 2\n", "");
  const auto rc = read_robot_config(parse_string(t, "r.yaml"));
  EXPECT_EQ(rc.params.raw.inertia.payload, 0.0);
  EXPECT_EQ(rc.params.raw.inertia.Theta_motor, 0.0);
  EXPECT_EQ(rc.params.raw.gravity, 9.81);
  EXPECT_EQ(rc.reduction, Reduction::Full);
}

TEST(ConfigRobot, UnknownKeysRefusedAtEveryLevel) {
  EXPECT_EQ(error_of(flow_config(", l_c: 1.0")),
            "r.yaml:3: robot.geometry.l_c: unknown key (expected one of: r_a r_b l_a l_b "
            "theta_deg l_TP l_TO)");
  EXPECT_EQ(error_of(flow_config("", "robto: {}\n")).rfind("r.yaml:10: robto: unknown key", 0), 0u)
      << error_of(flow_config("", "robto: {}\n"));
  EXPECT_EQ(error_of(replace(flow_config(), "  gravity: 9.81\n", "  gravity: 9.81\n  g2: 1\n")),
            "r.yaml:8: robot.g2: unknown key (expected one of: geometry inertia friction gravity)");
  EXPECT_EQ(error_of(flow_config("", "  lvl: 1\n")),
            "r.yaml:10: model.lvl: unknown key (expected one of: reduction shaft)");
  // other known sections are left to their own readers
  EXPECT_EQ(error_of(flow_config("", "bus: {interface: vcan0}\n")), "(no error)");
}

TEST(ConfigRobot, MissingKeysNamed) {
  const std::string e = error_of(replace(flow_config(), "l_a: 0.350, ", ""));
  EXPECT_EQ(e, "r.yaml:2: robot.geometry.l_a: missing key");
  EXPECT_EQ(error_of("model: {reduction: 0}\n"), "r.yaml:1: robot: missing key");
  EXPECT_EQ(error_of(replace(flow_config(), "m_AB: 0.9109892, ", "")),
            "r.yaml:4: robot.inertia.m_AB: missing key");
}

TEST(ConfigRobot, WrongTypesNamed) {
  EXPECT_EQ(error_of(replace(flow_config(), "l_b: 0.8899", "l_b: long")),
            "r.yaml:2: robot.geometry.l_b: got a string 'long' (expected a number)");
  EXPECT_EQ(error_of(replace(flow_config(), "[0, 120, 240]", "[0, 120]")),
            "r.yaml:3: robot.geometry.theta_deg: got a sequence (expected a sequence of 3 values)");
  EXPECT_EQ(error_of(replace(flow_config(), "reduction: 2", "reduction: full")),
            "r.yaml:9: model.reduction: got a string 'full' (expected an integer)");
  EXPECT_EQ(error_of(replace(flow_config(), "reduction: 2", "reduction: 4")),
            "r.yaml:9: model.reduction: 4 out of range (expected in [0, 3])");
  EXPECT_EQ(error_of(replace(flow_config(), "m_T: 0.42140", "m_T: .nan")),
            "r.yaml:5: robot.inertia.m_T: got a non-finite number .nan (expected a finite number)");
  EXPECT_EQ(error_of(replace(flow_config(), "m_P: 0.13107", "m_P: -0.1")),
            "r.yaml:4: robot.inertia.m_P: -0.1 out of range (expected >= 0)");
}

TEST(ConfigRobot, ModelValidationReportedAtTheKeysLine) {
  // rods too short: make_params names robot.geometry.l_b
  const std::string e =
      error_of(replace(replace(flow_config(), "l_b: 0.8899", "l_b: 0.1"), "l_a: 0.350", "l_a: 0.05"));
  EXPECT_EQ(e.rfind("r.yaml:2: robot.geometry.l_b: too short to reach", 0), 0u) << e;
  // Theta_BC inconsistent with m_BC
  const std::string e2 = error_of(replace(flow_config(), "Theta_BC: 0.0065928", "Theta_BC: 0.1"));
  EXPECT_EQ(e2.rfind("r.yaml:4: robot.inertia.Theta_BC: inconsistent with m_BC", 0), 0u) << e2;
  // coinciding drive axes
  const std::string e3 = error_of(replace(flow_config(), "[0, 120, 240]", "[0, 0, 240]"));
  EXPECT_EQ(e3.rfind("r.yaml:3: robot.geometry.theta_deg: ", 0), 0u) << e3;
}

TEST(ConfigRobot, ParseReduction) {
  Reduction r{};
  EXPECT_TRUE(delta::config::parse_reduction("3", r));
  EXPECT_EQ(r, Reduction::NoShaftNoRod);
  EXPECT_FALSE(delta::config::parse_reduction("4", r));
  EXPECT_FALSE(delta::config::parse_reduction("01", r));
  EXPECT_FALSE(delta::config::parse_reduction("", r));
}

// robot.friction (optional; absent = none) and model.shaft: read, defaults, and refusals
// with FILE:LINE: KEY as every other key.
TEST(ConfigRobot, FrictionAndShaft) {
  const auto none = read_robot_config(parse_string(flow_config(), "r.yaml"));
  EXPECT_FALSE(delta::model::has_friction(none.params.raw.friction));
  EXPECT_EQ(none.params.raw.friction.smoothing, 0.05);
  EXPECT_EQ(none.params.raw.shaft, delta::model::ShaftModel::Equivalent);
  const std::string with = replace(flow_config("", "  shaft: rigid\n"), "  gravity: 9.81\n",
                                   "  friction:\n"                                      // 7
                                   "    viscous: [0.3, 0.3, 0.3, 0.002]\n"              // 8
                                   "    coulomb: [1.0, 1.1, 1.2, 0.02]\n"               // 9
                                   "    smoothing: 0.04\n"                              // 10
                                   "  gravity: 9.81\n");
  const auto rc = read_robot_config(parse_string(with, "r.yaml"));
  EXPECT_EQ(rc.params.raw.friction.viscous[3], 0.002);
  EXPECT_EQ(rc.params.raw.friction.coulomb[2], 1.2);
  EXPECT_EQ(rc.params.raw.friction.smoothing, 0.04);
  EXPECT_EQ(rc.params.raw.shaft, delta::model::ShaftModel::Rigid);
  EXPECT_EQ(error_of(replace(with, "coulomb: [1.0, 1.1", "coulomb: [1.0, -1.1")),
            "r.yaml:9: robot.friction.coulomb[1]: -1.1 out of range (expected >= 0)");
  EXPECT_EQ(error_of(replace(with, "viscous: [0.3, 0.3, 0.3, 0.002]", "viscous: [0.3, 0.3, -0.3, 0.002]")),
            "r.yaml:8: robot.friction.viscous[2]: -0.3 out of range (expected >= 0)");
  EXPECT_EQ(error_of(replace(with, "smoothing: 0.04", "smoothing: 0")),
            "r.yaml:10: robot.friction.smoothing: 0 out of range (expected > 0)");
  EXPECT_EQ(error_of(replace(with, "    smoothing: 0.04\n", "    smoothing: 0.04\n    stiction: 2\n")),
            "r.yaml:11: robot.friction.stiction: unknown key (expected one of: viscous coulomb smoothing)");
  EXPECT_EQ(error_of(replace(with, "shaft: rigid", "shaft: telescopic")),
            "r.yaml:14: model.shaft: unknown value 'telescopic' (expected one of: equivalent rigid)");
}
