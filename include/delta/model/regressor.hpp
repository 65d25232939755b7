#pragma once
// The model, linear in its parameters: tau = Y(q, qd, qdd) theta.
//
// theta holds the physical parameters of the robot (robot.inertia and robot.friction):
//
//   0 m_P        platform mass, payload included [kg]
//   1 m_BC       one rod of a parallelogram [kg]
//   2 Theta_BC   one rod's inertia about its centre [kg m^2]
//   3 m_T        telescopic shaft mass [kg]
//   4 Theta_T    telescopic shaft inertia [kg m^2]
//   5 Theta_Tphi fourth axis inertia [kg m^2]
//   6 Theta_AB   crank inertia about the drive axis, m_AB l_AB^2 + Theta_motor [kg m^2]
//   7 m_AB l_AB  crank first moment [kg m]
//   8..11        viscous friction b_1..b_4 [N m s/rad]
//   12..15       Coulomb friction c_1..c_4 [N m] (law: c tanh(qd / v_s), v_s fixed)
//
// The derived masses of the report are linear in them (m_BC2 = 4 Theta_BC / l_b^2,
// m_BC1 = 2 m_BC - 2 m_BC2, m_T2 = 2 Theta_T / L(p)^2, m_T1 = m_T - 2 m_T2; the rigid
// shaft's force is linear in m_T and Theta_T), and so is the whole model. Column k of Y
// is computed by the controller's own code: mass_model() and inverse_dynamics() of
// dynamics.hpp evaluated for parameters that are 1 in entry k and 0 elsewhere (friction
// columns: friction_torque() with unit coefficients). So Y theta is the inverse dynamics
// by construction; tests/model/test_regressor.cpp checks it to 1e-12 at random states,
// every reduction level and both shaft models.
//
// Fixed-size, no heap, no exceptions: usable per sample (tests/bench: < 1 us).
#include <Eigen/Core>

#include "delta/model/dynamics.hpp"

namespace delta::model {

enum ParamIndex : int {
  kParMP = 0,
  kParMBC = 1,
  kParThetaBC = 2,
  kParMT = 3,
  kParThetaT = 4,
  kParThetaTphi = 5,
  kParThetaAB = 6,
  kParMABlAB = 7,
  kParViscous = 8,   ///< + j, joint j = 0..3
  kParCoulomb = 12,  ///< + j
  kParamCount = 16,
};
inline constexpr int kInertialParams = 8;

using ParamVector = Eigen::Matrix<double, kParamCount, 1>;
using Regressor = Eigen::Matrix<double, 4, kParamCount>;

/// Short name of parameter k ("m_P", "Theta_BC", "b_1", "c_4", ...); "?" out of range.
const char* param_name(int k);
/// Its unit ("kg", "kg m^2", "kg m", "N m s/rad", "N m").
const char* param_unit(int k);

/// theta of a parameter set: m_P + payload, ..., Theta_AB = m_AB l_AB^2 + Theta_motor.
ParamVector parameter_vector(const Params& P, double payload);

/// Y at the state in kd (inverse_kinematics() and differential_kinematics() done) with
/// the fourth axis at speed phid and acceleration phidd, for reduction level `red` and
/// P's shaft model and friction smoothing. Columns of parameters a level leaves out are 0.
Status regressor(const Params& P, Reduction red, const KinData& kd, double phid, double phidd,
                 Regressor& Y);

}  // namespace delta::model
