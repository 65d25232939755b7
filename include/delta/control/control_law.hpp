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
//                      tau_4 = Theta_Tphi (phidd_d + Kd4 e4_dot + Kp4 e4) + h_4, h_4 the
//                      fourth axis' friction at its measured speed.
// The laws themselves are instantaneous; the controller (controller.hpp) decides at which
// instants the desired and the measured state are taken, predicts the measured state
// across the loop delay with predict_state(), and derives default gains from that delay
// with ct_gains_for_delay() / pd_gains_for_delay().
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

/// A gain entry < 0 means "derive from the loop delay" (the default): the Controller
/// replaces it with the entry of pd_gains_for_delay() / ct_gains_for_delay().
inline constexpr double kDerivedGain = -1.0;

/// Decentralised PD gains: Kp [N m/rad], Kd [N m s/rad]; entries < 0: derived.
struct PdGains {
  Vec4 kp{Vec4::Constant(kDerivedGain)};
  Vec4 kd{Vec4::Constant(kDerivedGain)};
};

/// Computed-torque gains (acceleration level): Kp [1/s^2], Kd [1/s]; entries < 0: derived.
struct CtGains {
  Vec4 kp{Vec4::Constant(kDerivedGain)};
  Vec4 kd{Vec4::Constant(kDerivedGain)};
};

/// The gain rule. Each joint, seen through the computed-torque law, is a double
/// integrator closed with Kp = w^2, Kd = 2 w (critically damped, zeta = 1), and the loop
/// carries an effective delay tau_d. The open loop (2 w s + w^2) e^{-s tau_d} / s^2 crosses
/// over at w_c = sqrt(2 + sqrt 5) w = 2.058 w with 76.3 deg of phase margin before the
/// delay; the delay takes w_c tau_d. The rule w = 1 / (6 tau_d) leaves about 56.7 deg
/// (w tau_d = 0.27 would leave 45 deg). kGainBandwidthDelay is that product w tau_d.
inline constexpr double kGainBandwidthDelay = 1.0 / 6.0;

/// Natural frequency w [rad/s] of the rule for an effective loop delay [s] (> 0).
double gain_bandwidth(double delay_s);

/// Computed-torque gains of the rule: Kp = w^2 [1/s^2], Kd = 2 w [1/s], all four joints.
CtGains ct_gains_for_delay(double delay_s);

/// PD gains of the rule for the inertia the joints see: Kp = m w^2 [N m/rad],
/// Kd = 2 m w [N m s/rad], m = the smallest eigenvalue of M (joint_space_model at a
/// reference pose) for the three cranks, so that no coupled mode is faster than w, and
/// Theta_Tphi for the fourth axis.
PdGains pd_gains_for_delay(double delay_s, const Mat3& M, double theta_phi);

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

/// True computed torque with M, h from actual_joint_model(); `theta_phi` = Theta_Tphi,
/// `h_phi` the fourth axis' friction at the measured state (model::friction_torque).
void computed_torque_law(const CtGains& g, const Mat3& M, const Vec3& h, double theta_phi, double h_phi,
                         const JointTarget& d, const JointState& a, LawOutput& out);

/// The model's joint accelerations under torque `tau` at state `a`:
/// qdd_1..3 = M(q)^-1 (tau_1..3 - h(q, qd)), qdd_4 = (tau_4 - friction_4) / Theta_Tphi [rad/s^2].
/// `kd` is scratch.
model::Status model_acceleration(const model::Params& P, model::Reduction red, double payload,
                                 double theta_phi, const JointState& a, const Vec4& tau,
                                 model::KinData& kd, Vec4& qdd);

/// The state `dt` [s] later under a torque `tau` [N m] held constant over dt, by the
/// model (one explicit midpoint step: two evaluations of model_acceleration(), local
/// error O(dt^3)). The building block of the delay compensation: the measured state is
/// carried forward with the torques already sent but not yet seen in the feedback.
model::Status predict_state(const model::Params& P, model::Reduction red, double payload,
                            double theta_phi, const JointState& a, const Vec4& tau, double dt,
                            model::KinData& kd, JointState& out);

}  // namespace delta::control
