#include "delta/model/params.hpp"

#include <cmath>
#include <numbers>
#include <string>

namespace delta::model {
namespace {

bool finite_all(std::initializer_list<double> v) {
  for (double x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

bool fail(ParamError& err, std::string key, std::string reason) {
  err.key = std::move(key);
  err.reason = std::move(reason);
  return false;
}

}  // namespace

void derive_rod_masses(Params& p) {
  const double lb = p.raw.geometry.l_b;
  p.m_BC2 = 4.0 * p.raw.inertia.Theta_BC / (lb * lb);  // eq. (27)
  p.m_BC1 = 2.0 * p.raw.inertia.m_BC - 2.0 * p.m_BC2;  // eq. (28), as corrected
}

bool make_params(const RawParams& raw, Params& out, ParamError& err) {
  const Geometry& g = raw.geometry;
  const Inertia& m = raw.inertia;
  const std::string G = "robot.geometry.";
  const std::string I = "robot.inertia.";

  struct Named {
    const char* key;
    double value;
    bool strictly_positive;
  };
  const Named geo[] = {{"r_a", g.r_a, true}, {"r_b", g.r_b, false}, {"l_a", g.l_a, true},
                       {"l_b", g.l_b, true}};
  for (const auto& n : geo) {
    if (!std::isfinite(n.value)) return fail(err, G + n.key, "must be a finite number");
    if (n.value < 0.0 || (n.strictly_positive && n.value == 0.0))
      return fail(err, G + n.key, n.strictly_positive ? "must be > 0 m" : "must be >= 0 m");
  }
  if (!finite_all({g.l_TP, g.l_TO})) return fail(err, G + "l_TP", "l_TP and l_TO must be finite");
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(g.theta_deg[i]))
      return fail(err, G + "theta_deg[" + std::to_string(i) + "]", "must be a finite angle");
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      double diff = std::fmod(std::fabs(g.theta_deg[i] - g.theta_deg[j]), 360.0);
      if (diff < 1.0 || diff > 359.0)
        return fail(err, G + "theta_deg", "drive axis directions must differ by at least 1 deg");
    }
  }
  const double r = g.r_a - g.r_b;
  // The rod must reach the robot's vertical axis from some crank position:
  // the horizontal distance of the nearest crank tip is |r| - l_a.
  if (g.l_b <= std::fabs(r) - g.l_a)
    return fail(err, G + "l_b",
                "too short to reach the robot axis: l_b = " + std::to_string(g.l_b) +
                    " m <= |r_a - r_b| - l_a = " + std::to_string(std::fabs(r) - g.l_a) + " m");

  const Named inert[] = {{"m_P", m.m_P, false},         {"payload", m.payload, false},
                         {"m_BC", m.m_BC, false},       {"Theta_BC", m.Theta_BC, false},
                         {"m_T", m.m_T, false},         {"Theta_T", m.Theta_T, false},
                         {"Theta_Tphi", m.Theta_Tphi, false}, {"m_AB", m.m_AB, false},
                         {"l_AB", m.l_AB, false},       {"Theta_motor", m.Theta_motor, false}};
  for (const auto& n : inert) {
    if (!std::isfinite(n.value)) return fail(err, I + n.key, "must be a finite number");
    if (n.value < 0.0) return fail(err, I + n.key, "must be >= 0");
  }
  const std::string F = "robot.friction.";
  for (int j = 0; j < 4; ++j) {
    std::string idx = "[";  // appended, not "[" + a temporary (GCC 12 -O3: a false -Wrestrict)
    idx += std::to_string(j);
    idx += ']';
    std::string viscous = F;
    viscous.append("viscous").append(idx);
    std::string coulomb = F;
    coulomb.append("coulomb").append(idx);
    const double b = raw.friction.viscous[static_cast<std::size_t>(j)];
    const double c = raw.friction.coulomb[static_cast<std::size_t>(j)];
    if (!std::isfinite(b) || b < 0.0) return fail(err, viscous, "must be a finite number >= 0 N m s/rad");
    if (!std::isfinite(c) || c < 0.0) return fail(err, coulomb, "must be a finite number >= 0 N m");
  }
  if (!std::isfinite(raw.friction.smoothing) || raw.friction.smoothing <= 0.0)
    return fail(err, F + "smoothing", "must be a finite number > 0 rad/s");
  if (raw.shaft != ShaftModel::Equivalent && raw.shaft != ShaftModel::Rigid)
    return fail(err, "model.shaft", "must be equivalent or rigid");
  if (!std::isfinite(raw.gravity) || raw.gravity < 0.0)
    return fail(err, "robot.gravity", "must be a finite number >= 0 m/s^2");

  Params p;
  p.raw = raw;
  p.r = r;
  for (int i = 0; i < 3; ++i) {
    const double th = g.theta_deg[i] * std::numbers::pi / 180.0;
    p.cos_theta[i] = std::cos(th);
    p.sin_theta[i] = std::sin(th);
  }
  derive_rod_masses(p);
  if (p.m_BC1 < 0.0)
    return fail(err, I + "Theta_BC",
                "inconsistent with m_BC: 4 Theta_BC / l_b^2 = " + std::to_string(p.m_BC2) +
                    " kg exceeds m_BC (a rod's inertia about its centre cannot exceed m l^2 / 4)");
  p.Theta_AB = m.m_AB * m.l_AB * m.l_AB + m.Theta_motor;
  out = p;
  return true;
}

bool has_friction(const Friction& f) {
  for (std::size_t j = 0; j < 4; ++j)
    if (f.viscous[j] != 0.0 || f.coulomb[j] != 0.0) return true;
  return false;
}

Params default_params() {
  Params p;
  ParamError err;
  make_params(RawParams{}, p, err);
  return p;
}

}  // namespace delta::model
