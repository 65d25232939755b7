#include "delta/model/regressor.hpp"

#include <array>
#include <cmath>

namespace delta::model {
namespace {

constexpr std::array<const char*, kParamCount> kNames = {
    "m_P", "m_BC", "Theta_BC", "m_T", "Theta_T", "Theta_Tphi", "Theta_AB", "m_AB l_AB",
    "b_1", "b_2",  "b_3",      "b_4", "c_1",     "c_2",        "c_3",      "c_4"};

constexpr std::array<const char*, kParamCount> kUnits = {
    "kg",        "kg",        "kg m^2",    "kg",        "kg m^2", "kg m^2", "kg m^2", "kg m",
    "N m s/rad", "N m s/rad", "N m s/rad", "N m s/rad", "N m",    "N m",    "N m",    "N m"};

/// P with every inertial parameter and all friction 0 but parameter k = 1 (k < 8): the
/// parameters for which the model's torque is column k of Y. The derived masses come
/// from the same derivation as make_params(); Theta_AB is the parameter itself (so that
/// m_AB l_AB and Theta_AB are separate columns).
Params unit_params(const Params& P, int k) {
  Params Q = P;
  Inertia& in = Q.raw.inertia;
  in = Inertia{0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  Q.raw.friction.viscous.fill(0.0);
  Q.raw.friction.coulomb.fill(0.0);
  switch (k) {
    case kParMP: in.m_P = 1.0; break;
    case kParMBC: in.m_BC = 1.0; break;
    case kParThetaBC: in.Theta_BC = 1.0; break;
    case kParMT: in.m_T = 1.0; break;
    case kParThetaT: in.Theta_T = 1.0; break;
    case kParThetaTphi: in.Theta_Tphi = 1.0; break;
    case kParMABlAB:
      in.m_AB = 1.0;
      in.l_AB = 1.0;
      break;
    default: break;
  }
  derive_rod_masses(Q);
  Q.Theta_AB = k == kParThetaAB ? 1.0 : 0.0;
  return Q;
}

}  // namespace

const char* param_name(int k) { return k >= 0 && k < kParamCount ? kNames[static_cast<std::size_t>(k)] : "?"; }

const char* param_unit(int k) { return k >= 0 && k < kParamCount ? kUnits[static_cast<std::size_t>(k)] : "?"; }

ParamVector parameter_vector(const Params& P, double payload) {
  const Inertia& in = P.raw.inertia;
  ParamVector th;
  th[kParMP] = in.m_P + payload;
  th[kParMBC] = in.m_BC;
  th[kParThetaBC] = in.Theta_BC;
  th[kParMT] = in.m_T;
  th[kParThetaT] = in.Theta_T;
  th[kParThetaTphi] = in.Theta_Tphi;
  th[kParThetaAB] = P.Theta_AB;
  th[kParMABlAB] = in.m_AB * in.l_AB;
  for (int j = 0; j < 4; ++j) {
    th[kParViscous + j] = P.raw.friction.viscous[static_cast<std::size_t>(j)];
    th[kParCoulomb + j] = P.raw.friction.coulomb[static_cast<std::size_t>(j)];
  }
  return th;
}

Status regressor(const Params& P, Reduction red, const KinData& kd, double phid, double phidd,
                 Regressor& Y) {
  if (!std::isfinite(phid) || !std::isfinite(phidd)) return {Code::NonFinite, -1};
  Y.setZero();
  for (int k = 0; k < kInertialParams; ++k) {
    const Params Q = unit_params(P, k);
    Vec4 tau;
    const Status st = inverse_dynamics(Q, mass_model(Q, red, 0.0, kd.p), kd, phid, phidd, tau);
    if (!st.ok()) return st;
    Y.col(k) = tau;
  }
  for (int j = 0; j < 4; ++j) {
    Friction unit;
    unit.smoothing = P.raw.friction.smoothing;
    const double qd = j < 3 ? kd.qd[j] : phid;
    unit.viscous[static_cast<std::size_t>(j)] = 1.0;
    Y(j, kParViscous + j) = friction_torque(unit, j, qd);
    unit.viscous[static_cast<std::size_t>(j)] = 0.0;
    unit.coulomb[static_cast<std::size_t>(j)] = 1.0;
    Y(j, kParCoulomb + j) = friction_torque(unit, j, qd);
  }
  return {};
}

}  // namespace delta::model
