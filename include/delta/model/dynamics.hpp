#pragma once
// Inverse dynamics of the delta robot by the Lagrange-multiplier scheme of the report
// (eqs. 45-49, Annex B) with the corrections of the errata applied. The telescopic
// shaft mass split m_T2 (eq. 29) depends on the pose; as in the report it is evaluated
// at the current pose and held constant in the Lagrange derivatives (an approximation:
// reduction levels 1 and 3, without the shaft, are exact for their mass model).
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
};

/// Masses for a reduction level and payload at platform position p.
MassModel mass_model(const Params& P, Reduction red, double payload, const Vec3& p);

/// Shaft split of eqs. (29)-(30) at p (zero shaft when Theta_T = m_T = 0).
ShaftMasses shaft_masses(const Params& P, const Vec3& p);

/// Crank torques tau_1..3 and the fourth-axis torque tau_4 = Theta_Tphi phidd [N m].
/// kd must hold inverse_kinematics() and differential_kinematics() results.
Status inverse_dynamics(const Params& P, const MassModel& m, const KinData& kd, double phidd,
                        Vec4& tau);

/// Joint-space form of the same model for the three cranks: tau = M qdd + h at the
/// state in kd (its q, qd; its qdd is not used). Used by the computed-torque law.
Status joint_space_model(const Params& P, const MassModel& m, const KinData& kd, Mat3& M,
                         Vec3& h);

/// Total energy K + P of the equivalent-mass model at the state in kd [J]
/// (potential zero at z = 0, q = 0). Used to check power balance.
double energy(const Params& P, const MassModel& m, const KinData& kd);

}  // namespace delta::model
