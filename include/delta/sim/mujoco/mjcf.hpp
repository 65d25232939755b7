#pragma once
// MJCF (MuJoCo XML) models of the delta robot, generated from model::Params, for an
// independent multibody check of the inverse dynamic model.
//
// Two kinds of model, both written already assembled at a home pose (joint `ref`
// values are the home joint values, so qpos holds the physical coordinates: crank
// angle q_i [rad], platform position [m]):
//
//  * PointMass: the SAME equivalent point masses as the report's model, one MJCF per
//    reduction level and payload. Any difference to model::inverse_dynamics is a bug
//    in one of them (or the m_T2 bookkeeping, see below).
//      - platform: a body on three slide joints (no rotation) carrying
//        m_P + payload + 3 m_BC2 + m_T2;
//      - crank i: a hinge at A_i carrying m_AB at l_AB and m_BC2 at B_i (the B end of
//        the rods, kinetic energy m_BC2 l_a^2 qd^2 / 2). The report's crank kinetic
//        energy is Theta_AB qd^2 / 2 with Theta_AB = m_AB l_AB^2 + Theta_motor: the
//        point mass m_AB gives m_AB l_AB^2, the motor part is the hinge armature;
//      - rod pair i: one body on a ball joint at B_i carrying m_BC1 at its midpoint,
//        closed to the platform by a `connect` equality at C_i;
//      - telescopic shaft: m_T2 on the platform (above), m_T1 on a body on three
//        slides tied by `joint` equalities (polycoef 0 0.5) to the platform slides, so
//        it moves with the shaft midpoint (p + (0, 0, l_TP + l_TO)) / 2.
//    m_T2 and m_T1 depend on the pose (eq. 29); the model holds them constant in the
//    Lagrange derivatives. ConstrainedInverse sets body_mass of platform and shaft
//    body for every evaluated pose, which is the same approximation.
//    Levels without the shaft (1, 3) have no shaft body; levels without m_BC1 (2, 3)
//    have massless rods.
//
//  * Rigid: rods and cranks as rigid bodies with distributed mass, from the same CAD
//    numbers, standing for "the real robot" (Fig. 9 of the report: the SimMechanics
//    model). Assumptions, each a choice made here:
//      - each parallelogram is two rods, mass m_BC and inertia Theta_BC about the
//        centre (transverse), centre of mass at mid-length, a thin tube (axial inertia
//        RigidOptions::rod_axial_inertia), on ball joints at both ends, the two rods
//        RigidOptions::parallelogram_width apart along the drive axis. The width drops
//        out of the dynamics (both rods move like the central one) but makes the
//        parallelogram real; its second rod's constraint is redundant, which the
//        least-squares solve handles;
//      - crank: a rigid body of mass m_AB with centre of mass at l_AB, inertia about
//        the drive axis m_AB l_AB^2 + RigidOptions::crank_central_inertia (the CAD
//        table gives Theta_AB = m_AB l_AB^2, i.e. central inertia 0), plus the motor
//        inertia Theta_motor as hinge armature;
//      - telescopic shaft: a rigid rod of mass m_T, centre of mass at the midpoint of
//        the joint-to-joint segment from (0, 0, l_TO) to p + (0, 0, l_TP), transverse
//        inertia Theta_T about that centre (axial: shaft_axial_inertia), hung from a
//        ball joint at the base; the telescope is a massless slider along the shaft
//        axis closed to the platform by a `connect`. The centre of mass is a body on
//        a second slider held at half the length by a `joint` equality.
//      - platform: m_P + payload, translation only (the parallelograms keep it from
//        rotating; here three slide joints do).
//    Every rod, shaft and slider body also carries tiny inertia (kTinyInertia) so
//    spins about its own axis are not singular.
//
// The fourth axis (tau_4 = Theta_Tphi phidd) is not part of these models.
#include <string>

#include "delta/model/kinematics.hpp"
#include "delta/model/params.hpp"

namespace delta::sim::mujoco {

/// Which equivalent of the robot to build.
enum class BodyModel : int {
  PointMass = 0,  ///< the report's equivalent point masses (per reduction level)
  Rigid = 1,      ///< rods, cranks and shaft as rigid bodies with distributed mass
};

/// Assumptions of the rigid-body model that the CAD numbers do not fix.
struct RigidOptions {
  double parallelogram_width = 0.050;    ///< distance between the two rods of a chain [m]
  double rod_axial_inertia = 2.0e-7;     ///< one rod about its own axis [kg m^2]
  double crank_central_inertia = 0.0;    ///< crank about its centre, drive-axis direction [kg m^2]
  double shaft_axial_inertia = 2.0e-6;   ///< shaft about its own axis [kg m^2]
};

/// Default regularisation (ModelSpec::tiny_inertia, tiny_mass): MuJoCo refuses moving
/// bodies with a mass or principal inertia below mjMINVAL = 1e-15, and a forward
/// simulation needs the rod spins to have some inertia.
inline constexpr double kTinyInertia = 1e-10;  ///< [kg m^2]
inline constexpr double kTinyMass = 1e-10;     ///< [kg]

/// Everything that defines one generated MJCF.
struct ModelSpec {
  BodyModel kind = BodyModel::PointMass;
  model::Reduction reduction = model::Reduction::Full;  ///< PointMass only
  double payload = 0.0;                                 ///< [kg], added to the platform
  model::Vec3 home{0.0, 0.0, -0.7556};                   ///< assembly pose [m]
  RigidOptions rigid;
  /// Inertia and mass written where the equivalent has none (rod spins, massless rods
  /// of levels 2 and 3, telescope slider, crank axes other than the drive axis). They
  /// are the only difference between the point-mass MJCF and the model: the torque
  /// error scales with them (about 1e-9 of max |tau| at 1e-10).
  double tiny_inertia = kTinyInertia;  ///< [kg m^2]
  double tiny_mass = kTinyMass;        ///< [kg]
};

/// Constraint softness written into every equality (stiff: see the platform notes).
inline constexpr const char* kEqualitySolref = "0.002 1";
inline constexpr const char* kEqualitySolimp = "0.9999 0.9999 0.001 0.5 2";

/// Names used in the generated MJCF (index i = 0..2 is the chain, j = 0..1 the rod).
struct Names {
  static constexpr const char* platform = "platform";
  static constexpr const char* platform_slide[3] = {"px", "py", "pz"};
  static constexpr const char* crank[3] = {"crank0", "crank1", "crank2"};
  static constexpr const char* crank_joint[3] = {"q0", "q1", "q2"};
  static constexpr const char* motor[3] = {"tau0", "tau1", "tau2"};
  // rods: "rod<i>" (point mass) or "rod<i>_<j>" (rigid), ball joints "ball<i>[_<j>]"
  static constexpr const char* shaft_mid = "shaft_mid";    ///< point-mass m_T1 body
  static constexpr const char* shaft = "shaft";            ///< rigid shaft (ball at base)
  static constexpr const char* shaft_com = "shaft_com";    ///< rigid shaft mass on a slider
  static constexpr const char* shaft_tip = "shaft_tip";    ///< telescope slider
};

/// Platform-side mass of the point-mass model at pose p: m_P + payload + 3 m_BC2 + m_T2.
double point_platform_mass(const model::Params& P, const ModelSpec& spec, const model::Vec3& p);
/// Shaft-midpoint mass m_T1 of the point-mass model at pose p (0 without the shaft).
double point_shaft_mass(const model::Params& P, const ModelSpec& spec, const model::Vec3& p);
/// True if the point-mass model of this reduction level has the shaft body.
bool has_shaft(const ModelSpec& spec);

/// Writes the MJCF of `spec` for robot `P` into `xml`. Returns false with a reason in
/// `err` if the home pose is not reachable. Numbers are written with 17 digits.
bool make_mjcf(const model::Params& P, const ModelSpec& spec, std::string& xml, std::string& err);

}  // namespace delta::sim::mujoco
