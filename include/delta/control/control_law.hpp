#pragma once
// Control laws, per cycle, pure and allocation-free. Joint vectors have four entries:
// 0..2 the cranks [rad], 3 the fourth axis phi [rad]; torques in N m at the joint.
//
// CSP (the drives close the position and velocity loops; the node feeds forward):
//   CspPosition  (report Fig. 1)  target q_d, no offsets
//   CspVelocity  (report Fig. 2)  target q_d, velocity offset qd_d from the extended IKM
//   CspTorque    (report Fig. 3)  target q_d, velocity offset qd_d, torque offset tau_ff
//                                 from the inverse dynamic model at its reduction level
// CST (the node closes the loop, the drives apply torque):
//   CstPd              tau = tau_ff + Kp (q_d - q) + Kd (qd_d - qd)
//   CstComputedTorque  tau = M(q) (qdd_d + Kd (qd_d - qd) + Kp (q_d - q)) + h(q, qd),
//                      M and h of model::joint_space_model at the ACTUAL state;
//                      tau_4 = Theta_Tphi (phidd_d + Kd4 e4_dot + Kp4 e4).
#include <cstdint>

#include "delta/control/limits.hpp"
#include "delta/model/dynamics.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::control {

enum class ControlMode : std::uint8_t {
  CspPosition,
  CspVelocity,
  CspTorque,
  CstPd,
  CstComputedTorque,
};

const char* mode_name(ControlMode m);
constexpr bool is_cst(ControlMode m) {
  return m == ControlMode::CstPd || m == ControlMode::CstComputedTorque;
}

/// Desired joint motion and feedforward from the model.
struct JointTarget {
  Vec4 q{Vec4::Zero()};       ///< [rad]
  Vec4 qd{Vec4::Zero()};      ///< [rad/s]
  Vec4 qdd{Vec4::Zero()};     ///< [rad/s^2]
  Vec4 tau_ff{Vec4::Zero()};  ///< [N m]
};

/// Measured joint state.
struct JointState {
  Vec4 q{Vec4::Zero()};
  Vec4 qd{Vec4::Zero()};
};

/// What a law produces for the four drives (SI). CSP laws fill position and the
/// offsets (torque = 0); CST laws fill torque and keep position = q_d for reference.
struct LawOutput {
  Vec4 position{Vec4::Zero()};         ///< target position [rad]
  Vec4 velocity_offset{Vec4::Zero()};  ///< [rad/s]
  Vec4 torque_offset{Vec4::Zero()};    ///< [N m]
  Vec4 torque{Vec4::Zero()};           ///< CST target torque [N m]
};

/// Decentralised PD gains: Kp [N m/rad], Kd [N m s/rad].
struct PdGains {
  Vec4 kp{4000.0, 4000.0, 4000.0, 20.0};
  Vec4 kd{60.0, 60.0, 60.0, 0.3};
};

/// Computed-torque gains (acceleration level): Kp [1/s^2], Kd [1/s].
struct CtGains {
  Vec4 kp{10000.0, 10000.0, 10000.0, 10000.0};
  Vec4 kd{200.0, 200.0, 200.0, 200.0};
};

/// Desired joint motion and computed-torque feedforward from a Cartesian sample:
/// IK -> qd, qdd (eqs. 15, 16) -> inverse dynamics at `red` with `payload`.
/// `kd` is scratch (left holding the sample's kinematics).
model::Status joint_target(const model::Params& P, model::Reduction red, double payload,
                           const model::CartesianSample& s, model::KinData& kd, JointTarget& out);

/// CSP laws (Figs. 1-3). `mode` must not be a CST mode (then the output is zeroed).
void csp_law(ControlMode mode, const JointTarget& d, LawOutput& out);

/// Decentralised PD plus feedforward.
void pd_law(const PdGains& g, const JointTarget& d, const JointState& a, LawOutput& out);

/// M(q) and h(q, qd) at the measured state: FK of q -> IK -> platform velocity ->
/// differential kinematics -> model::joint_space_model. `kd` is scratch.
model::Status actual_joint_model(const model::Params& P, model::Reduction red, double payload,
                                 const JointState& a, model::KinData& kd, Mat3& M, Vec3& h);

/// True computed torque with M, h from actual_joint_model(); `theta_phi` = Theta_Tphi.
void computed_torque_law(const CtGains& g, const Mat3& M, const Vec3& h, double theta_phi,
                         const JointTarget& d, const JointState& a, LawOutput& out);

}  // namespace delta::control
