#pragma once
// Inverse dynamics of the delta robot by the Lagrange-multiplier scheme of the report
// (eqs. 45-49, Annex B) with the corrections of the errata applied. The telescopic
// shaft mass split m_T2 (eq. 29) depends on the pose; as in the report it is evaluated
// at the current pose and held constant in the Lagrange derivatives (an approximation:
// reduction levels 1 and 3, without the shaft, are exact for their mass model).
// With model.shaft: rigid (ShaftModel::Rigid) the shaft is instead the rigid rod of the
// MuJoCo robot, whose platform force is exact (see shaft_force below).
// Joint friction (robot.friction) is added per joint at the joint speed:
// tau_f,j = b_j qd_j + c_j tanh(qd_j / v_s).
#include "delta/model/kinematics.hpp"

namespace delta::model {

/// Equivalent masses in effect for one evaluation: reduction applied, payload added,
/// shaft split at the pose. Cheap to build (no heap), so payload can change per cycle.
struct MassModel {
  double m_plat = 0.0;   ///< m_P + payload
  double m_BC1 = 0.0;
  double m_BC2 = 0.0;
  double m_T1 = 0.0;
  double m_T2 = 0.0;
  double Theta_AB = 0.0;
  double m_AB = 0.0;
  double l_AB = 0.0;
  double Theta_Tphi = 0.0;
  double m_T_rod = 0.0;      ///< rigid shaft (ShaftModel::Rigid): its mass [kg]
  double Theta_T_rod = 0.0;  ///< and its transverse inertia about the midpoint [kg m^2]
};

/// Masses for a reduction level and payload at platform position p.
MassModel mass_model(const Params& P, Reduction red, double payload, const Vec3& p);

/// Shaft split of eqs. (29)-(30) at p (zero shaft when Theta_T = m_T = 0).
ShaftMasses shaft_masses(const Params& P, const Vec3& p);

/// Friction torque of joint j (0..2 the cranks, 3 the fourth axis) at speed qd [N m].
double friction_torque(const Friction& f, int j, double qd);

/// Platform force of the rigid shaft (ShaftModel::Rigid), the rod from (0, 0, l_TO) to
/// s_tip = p + (0, 0, l_TP): with s = s_tip - (0, 0, l_TO), L = |s|, v = pd, a = pdd, its
/// Lagrangian K = m_T/8 |v|^2 + Theta_T/2 |s x v|^2 / L^4, U = m_T g (z + l_TP + l_TO) / 2 gives
///   F = m_T (a/4 + g/2 e_z) + Theta_T [a/L^2 - (s.a) s/L^4 - 2 (s.v) v/L^4 + 2 (s.v)^2 s/L^6].
/// `bias` = false leaves out gravity and the velocity terms (the part linear in a).
Vec3 shaft_force(const Params& P, double m_T, double Theta_T, const Vec3& p, const Vec3& pd,
                 const Vec3& pdd, bool bias = true);

/// Crank torques tau_1..3 and the fourth-axis torque tau_4 = Theta_Tphi phidd [N m], each
/// with its joint friction (crank speeds from kd, the fourth axis' speed phid).
/// kd must hold inverse_kinematics() and differential_kinematics() results.
Status inverse_dynamics(const Params& P, const MassModel& m, const KinData& kd, double phid,
                        double phidd, Vec4& tau);

/// Crank torques per kg on the platform at the state in kd [N m / kg]: what a unit point
/// mass moving with the platform needs (its kd.pdd and gravity). The model is linear in
/// the payload: tau(payload) = tau(0) + payload * y (the regressor's m_P column).
Status payload_torques(const Params& P, const KinData& kd, Vec3& y);

/// Joint-space form of the same model for the three cranks: tau = M qdd + h at the
/// state in kd (its q, qd; its qdd is not used); h includes the cranks' friction at kd.qd.
/// Used by the computed-torque law.
Status joint_space_model(const Params& P, const MassModel& m, const KinData& kd, Mat3& M,
                         Vec3& h);

/// Total energy K + P of the equivalent-mass model at the state in kd [J]
/// (potential zero at z = 0, q = 0). Used to check power balance.
double energy(const Params& P, const MassModel& m, const KinData& kd);

}  // namespace delta::model
