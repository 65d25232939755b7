#include "delta/config/robot.hpp"

#include <vector>

#include "delta/config/sections.hpp"

namespace delta::config {

model::RawParams read_robot_section(const Node& robot) {
  robot.only_keys({"geometry", "inertia", "friction", "gravity"});
  model::RawParams raw;

  const Node g = robot.map("geometry");
  g.only_keys({"r_a", "r_b", "l_a", "l_b", "theta_deg", "l_TP", "l_TO"});
  model::Geometry& geo = raw.geometry;
  geo.r_a = g.get<double>("r_a", Range::positive());
  geo.r_b = g.get<double>("r_b", Range::non_negative());
  geo.l_a = g.get<double>("l_a", Range::positive());
  geo.l_b = g.get<double>("l_b", Range::positive());
  geo.theta_deg = g.get_array<double, 3>("theta_deg", Range::between(-360.0, 360.0));
  geo.l_TP = g.get<double>("l_TP");
  geo.l_TO = g.get<double>("l_TO");

  const Node m = robot.map("inertia");
  m.only_keys({"m_P", "payload", "m_BC", "Theta_BC", "m_T", "Theta_T", "Theta_Tphi", "m_AB",
               "l_AB", "Theta_motor"});
  model::Inertia& in = raw.inertia;
  const Range nn = Range::non_negative();
  in.m_P = m.get<double>("m_P", nn);
  in.payload = m.get_or<double>("payload", 0.0, nn);
  in.m_BC = m.get<double>("m_BC", nn);
  in.Theta_BC = m.get<double>("Theta_BC", nn);
  in.m_T = m.get<double>("m_T", nn);
  in.Theta_T = m.get<double>("Theta_T", nn);
  in.Theta_Tphi = m.get<double>("Theta_Tphi", nn);
  in.m_AB = m.get<double>("m_AB", nn);
  in.l_AB = m.get<double>("l_AB", nn);
  in.Theta_motor = m.get_or<double>("Theta_motor", 0.0, nn);

  if (auto f = robot.find_map("friction")) {
    f->only_keys({"viscous", "coulomb", "smoothing"});
    model::Friction& fr = raw.friction;
    if (f->has("viscous")) fr.viscous = f->get_array<double, 4>("viscous", nn);
    if (f->has("coulomb")) fr.coulomb = f->get_array<double, 4>("coulomb", nn);
    fr.smoothing = f->get_or<double>("smoothing", fr.smoothing, Range::positive());
  }

  raw.gravity = robot.get_or<double>("gravity", 9.81, nn);
  return raw;
}

ModelSection read_model_section(const Node& model) {
  model.only_keys({"reduction", "shaft"});
  ModelSection out;
  out.reduction = static_cast<model::Reduction>(model.get_or<int>("reduction", 0, Range::between(0, 3)));
  out.shaft = model.get_enum_or<model::ShaftModel>(
      "shaft", model::ShaftModel::Equivalent,
      {{"equivalent", model::ShaftModel::Equivalent}, {"rigid", model::ShaftModel::Rigid}});
  return out;
}

RobotConfig read_robot_config(const Node& root) {
  root.only_keys(std::vector<std::string_view>(kTopLevelSections.begin(), kTopLevelSections.end()));
  RobotConfig out;
  out.file = root.file();
  model::RawParams raw = read_robot_section(root.map("robot"));
  if (auto m = root.find_map("model")) {
    const ModelSection ms = read_model_section(*m);
    out.reduction = ms.reduction;
    raw.shaft = ms.shaft;
  }
  model::ParamError err;
  if (!model::make_params(raw, out.params, err)) {
    // make_params names the key; report it where that key is written.
    throw ConfigError(root.file(), root.line_of(err.key), err.key, err.reason);
  }
  return out;
}

RobotConfig load_robot_config(const std::string& path) { return read_robot_config(load_file(path)); }

bool parse_reduction(const std::string& text, model::Reduction& out) {
  if (text.size() != 1 || text[0] < '0' || text[0] > '3') return false;
  out = static_cast<model::Reduction>(text[0] - '0');
  return true;
}

}  // namespace delta::config
