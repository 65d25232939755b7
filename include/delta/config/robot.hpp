#pragma once
// The robot/model part of the configuration: `robot:` (geometry, inertia, gravity)
// and `model:` (reduction level), read into model::RawParams and validated with
// model::make_params. See config/delta.yaml for every key, its unit and default.
//
//   robot:
//     geometry: {r_a, r_b, l_a, l_b, theta_deg: [3], l_TP, l_TO}     all required [m, deg]
//     inertia:  {m_P, payload = 0, m_BC, Theta_BC, m_T, Theta_T, Theta_Tphi,
//                m_AB, l_AB, Theta_motor = 0}                          [kg, kg m^2, m]
//     friction: {viscous: [4] = 0, coulomb: [4] = 0, smoothing = 0.05} optional, >= 0
//                                                   [N m s/rad, N m, rad/s]; cranks 1..3, phi
//     gravity: 9.81                                                    optional [m/s^2]
//   model:
//     reduction: 0                                                     optional, 0..3
//     shaft: equivalent                                                optional, equivalent | rigid
//
// Errors are ConfigError "FILE:LINE: KEY.PATH: reason"; validation failures of
// make_params are reported at the line of the key they name.
#include <string>

#include "delta/config/yaml.hpp"
#include "delta/model/params.hpp"

namespace delta::config {

struct RobotConfig {
  model::Params params;                          ///< validated, derived masses computed
  model::Reduction reduction = model::Reduction::Full;
  std::string file;                              ///< where it was read from
};

/// Reads the `robot:` mapping (unknown keys refused) into raw parameters, unvalidated.
model::RawParams read_robot_section(const Node& robot);
struct ModelSection {
  model::Reduction reduction = model::Reduction::Full;
  model::ShaftModel shaft = model::ShaftModel::Equivalent;
};
/// Reads the `model:` mapping; `reduction` defaults to 0 (full model), `shaft` to
/// equivalent (the report's m_T1 / m_T2).
ModelSection read_model_section(const Node& model);
/// Reads `robot` (required) and `model` (optional) from a document root and validates
/// them. Top-level keys outside kTopLevelSections are refused; other known sections
/// are left to their own readers.
RobotConfig read_robot_config(const Node& root);
/// load_file(path) + read_robot_config.
RobotConfig load_robot_config(const std::string& path);

/// Parses a reduction level given as text ("0".."3", e.g. from a command line).
/// Returns false if it is not one.
bool parse_reduction(const std::string& text, model::Reduction& out);

}  // namespace delta::config
