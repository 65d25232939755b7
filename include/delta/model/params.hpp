#pragma once
// Robot parameters: geometry and equivalent masses of the delta robot.
//
// Conventions (SI units throughout): base frame O in the plane of the drive axes,
// z up, the robot hangs below (z < 0). theta_i is the direction of drive axis i in
// the base plane; crank angle q_i > 0 means the crank points down. Parameters are
// immutable once built; the derived masses of eqs. (27)-(30) are computed, not typed.
#include <array>
#include <string>

namespace delta::model {

struct Geometry {
  double r_a = 0.200;   ///< base centre to drive axis [m]
  double r_b = 0.045;   ///< platform centre to rod joint [m]
  double l_a = 0.350;   ///< crank length [m]
  double l_b = 0.8899;  ///< rod (parallelogram) length [m]
  std::array<double, 3> theta_deg{0.0, 120.0, 240.0};  ///< drive axis directions [deg]
  double l_TP = 0.030;  ///< telescopic joint above the platform point [m]
  double l_TO = 0.0;    ///< telescopic joint height at the base [m]
};

struct Inertia {
  double m_P = 0.13107;          ///< platform equivalent mass, payload not included [kg]
  double payload = 0.0;          ///< payload mass [kg]
  double m_BC = 0.071477;        ///< one rod of a parallelogram (CAD); a chain has two [kg]
  double Theta_BC = 0.0065928;   ///< one rod's inertia about its centre (CAD) [kg m^2]
  double m_T = 0.42140;          ///< telescopic shaft mass [kg]
  double Theta_T = 0.020445;     ///< telescopic shaft inertia [kg m^2]
  double Theta_Tphi = 0.0007144; ///< fourth axis inertia about its own axis [kg m^2]
  double m_AB = 0.9109892;       ///< crank equivalent mass [kg]
  double l_AB = 0.1069968;       ///< crank centre of mass from the drive axis [m]
  double Theta_motor = 0.0;      ///< reflected motor inertia added to the crank [kg m^2]
};

/// Joint friction at the joint side (robot.friction; absent = none), per joint j (cranks
/// 1..3, fourth axis): tau_f,j = viscous_j qd_j + coulomb_j tanh(qd_j / smoothing). The
/// same law acts in the model (feedforward, delta-model) and in the simulated robot.
struct Friction {
  std::array<double, 4> viscous{};  ///< b_j [N m s/rad], >= 0
  std::array<double, 4> coulomb{};  ///< c_j [N m], >= 0
  double smoothing = 0.05;          ///< v_s [rad/s], > 0: width of the smoothed sign
};

/// How the model represents the telescopic shaft (model.shaft).
enum class ShaftModel : int {
  /// The report's equivalent point masses m_T1, m_T2 (eqs. 29-30), m_T2 = 2 Theta_T / L(p)^2
  /// evaluated at the pose and held constant in the Lagrange derivatives.
  Equivalent = 0,
  /// A rigid rod of mass m_T with transverse inertia Theta_T about its midpoint, from the
  /// ball at (0, 0, l_TO) to the platform joint p + (0, 0, l_TP) (the MuJoCo robot's shaft):
  /// its exact Lagrangian, still linear in m_T and Theta_T.
  Rigid = 1,
};

/// Reduction levels of the inverse dynamic model (Part III of the report).
enum class Reduction : int {
  Full = 0,          ///< everything
  NoShaft = 1,       ///< without the telescopic shaft (m_T = Theta_T = 0)
  NoRodMass = 2,     ///< without the rods' distributed mass m_BC1
  NoShaftNoRod = 3,  ///< both
};

struct RawParams {
  Geometry geometry;
  Inertia inertia;
  Friction friction;      ///< robot.friction (default: none)
  double gravity = 9.81;  ///< [m/s^2], acting along -z
  ShaftModel shaft = ShaftModel::Equivalent;  ///< model.shaft: the model's structure, not the robot's
};

/// Validated parameters with the derived quantities. Build with make_params().
struct Params {
  RawParams raw;
  // geometry, derived
  double r = 0.0;                    ///< r_a - r_b
  std::array<double, 3> cos_theta{}; ///< cos(theta_i)
  std::array<double, 3> sin_theta{}; ///< sin(theta_i)
  // equivalent masses, derived
  double m_BC2 = 0.0;     ///< eq. (27): 4 Theta_BC / l_b^2
  double m_BC1 = 0.0;     ///< eq. (28), corrected: 2 m_BC - 2 m_BC2
  double Theta_AB = 0.0;  ///< m_AB l_AB^2 + Theta_motor
};

/// Outcome of parameter validation: ok, or the key path and the reason.
struct ParamError {
  std::string key;     ///< e.g. "robot.geometry.l_b"
  std::string reason;  ///< human readable
};

/// Validates raw parameters and computes the derived ones. Returns false and fills
/// `err` on invalid input (negative lengths or masses, rods too short to reach, ...).
bool make_params(const RawParams& raw, Params& out, ParamError& err);

/// The rods' equivalent masses m_BC2 (27) and m_BC1 (28, corrected) from p.raw (linear in
/// m_BC and Theta_BC); make_params() uses it, so does the regressor (regressor.hpp).
void derive_rod_masses(Params& p);

/// Parameters of the report (Annex D) with the default geometry. Always valid.
Params default_params();

/// True if any friction coefficient is not zero.
bool has_friction(const Friction& f);

/// Pose-dependent telescopic-shaft masses of eqs. (29)-(30) at platform position p.
struct ShaftMasses {
  double m_T1 = 0.0;
  double m_T2 = 0.0;
};

}  // namespace delta::model
