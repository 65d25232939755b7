#include "delta/control/control_law.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace delta::control {

const char* mode_name(ControlMode m) {
  switch (m) {
    case ControlMode::CspPosition: return "csp_position";
    case ControlMode::CspVelocity: return "csp_velocity_ff";
    case ControlMode::CspTorque: return "csp_torque_ff";
    case ControlMode::CstPd: return "cst_pd";
    case ControlMode::CstComputedTorque: return "cst_computed_torque";
  }
  return "unknown";
}

model::Status joint_target(const model::Params& P, model::Reduction red, double payload,
                           const model::CartesianSample& s, model::KinData& kd, JointTarget& out) {
  if (!std::isfinite(s.phi) || !std::isfinite(s.phid) || !std::isfinite(s.phidd))
    return {model::Code::NonFinite, -1};
  model::Status st = model::inverse_kinematics(P, s.p, kd);
  if (!st.ok()) return st;
  st = model::differential_kinematics(P, s.pd, s.pdd, kd);
  if (!st.ok()) return st;
  const model::MassModel mm = model::mass_model(P, red, payload, s.p);
  Vec4 tau;
  st = model::inverse_dynamics(P, mm, kd, s.phid, s.phidd, tau);
  if (!st.ok()) return st;
  out.q << kd.q, s.phi;
  out.qd << kd.qd, s.phid;
  out.qdd << kd.qdd, s.phidd;
  out.tau_ff = tau;
  return {};
}

void csp_law(ControlMode mode, const JointTarget& d, LawOutput& out) {
  out.position = d.q;
  out.velocity_offset.setZero();
  out.torque_offset.setZero();
  out.torque.setZero();
  switch (mode) {
    case ControlMode::CspPosition: break;
    case ControlMode::CspVelocity: out.velocity_offset = d.qd; break;
    case ControlMode::CspTorque:
      out.velocity_offset = d.qd;
      out.torque_offset = d.tau_ff;
      break;
    case ControlMode::CstPd:
    case ControlMode::CstComputedTorque: out.position.setZero(); break;
  }
}

void pd_law(const PdGains& g, const JointTarget& d, const JointState& a, LawOutput& out) {
  out.position = d.q;
  out.velocity_offset.setZero();
  out.torque_offset.setZero();
  out.torque = d.tau_ff + g.kp.cwiseProduct(d.q - a.q) + g.kd.cwiseProduct(d.qd - a.qd);
}

model::Status actual_joint_model(const model::Params& P, model::Reduction red, double payload,
                                 const JointState& a, model::KinData& kd, Mat3& M, Vec3& h) {
  const Vec3 q = a.q.head<3>();
  const Vec3 qd = a.qd.head<3>();
  if (!q.allFinite() || !qd.allFinite()) return {model::Code::NonFinite, -1};
  Vec3 p;
  model::Status st = model::forward_kinematics(P, q, p);
  if (!st.ok()) return st;
  st = model::inverse_kinematics(P, p, kd);
  if (!st.ok()) return st;
  const Vec3 pd = model::platform_velocity(kd, qd);
  st = model::differential_kinematics(P, pd, Vec3::Zero(), kd);
  if (!st.ok()) return st;
  const model::MassModel mm = model::mass_model(P, red, payload, p);
  return model::joint_space_model(P, mm, kd, M, h);
}

void computed_torque_law(const CtGains& g, const Mat3& M, const Vec3& h, double theta_phi, double h_phi,
                         const JointTarget& d, const JointState& a, LawOutput& out) {
  const Vec4 e = d.q - a.q;
  const Vec4 ed = d.qd - a.qd;
  const Vec4 v = d.qdd + g.kd.cwiseProduct(ed) + g.kp.cwiseProduct(e);
  out.position = d.q;
  out.velocity_offset.setZero();
  out.torque_offset.setZero();
  out.torque.head<3>() = M * v.head<3>() + h;
  out.torque[3] = theta_phi * v[3] + h_phi;
}

}  // namespace delta::control

namespace delta::control {

double gain_bandwidth(double delay_s) { return kGainBandwidthDelay / delay_s; }

CtGains ct_gains_for_delay(double delay_s) {
  const double w = gain_bandwidth(delay_s);
  CtGains g;
  g.kp = Vec4::Constant(w * w);
  g.kd = Vec4::Constant(2.0 * w);
  return g;
}

PdGains pd_gains_for_delay(double delay_s, const Mat3& M, double theta_phi) {
  const double w = gain_bandwidth(delay_s);
  // Equal stiffness k on the cranks puts the closed-loop frequencies at sqrt(k / lambda_i(M)):
  // the stiffest mode is that of the smallest eigenvalue, so k = lambda_min w^2 keeps every
  // mode at or below w (with M's diagonal the symmetric mode oscillated at the Nyquist rate).
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(M, Eigen::EigenvaluesOnly);
  const double m_min = eig.info() == Eigen::Success ? eig.eigenvalues().minCoeff() : M.diagonal().minCoeff();
  Vec4 m(m_min, m_min, m_min, theta_phi);
  PdGains g;
  g.kp = m * (w * w);
  g.kd = m * (2.0 * w);
  return g;
}

model::Status model_acceleration(const model::Params& P, model::Reduction red, double payload,
                                 double theta_phi, const JointState& a, const Vec4& tau,
                                 model::KinData& kd, Vec4& qdd) {
  if (!tau.allFinite() || !std::isfinite(a.q[3]) || !std::isfinite(a.qd[3]))
    return {model::Code::NonFinite, -1};
  Mat3 M;
  Vec3 h;
  const model::Status st = actual_joint_model(P, red, payload, a, kd, M, h);
  if (!st.ok()) return st;
  // M is symmetric positive definite at a regular pose: Cholesky (fixed size, no heap).
  const Eigen::LLT<Mat3> llt(M);
  if (llt.info() != Eigen::Success) return {model::Code::Singular, -1};
  qdd.head<3>() = llt.solve(tau.head<3>() - h);
  const double f4 = model::friction_torque(P.raw.friction, 3, a.qd[3]);
  qdd[3] = theta_phi > 0.0 ? (tau[3] - f4) / theta_phi : 0.0;  // no fourth axis: nothing moves
  return {};
}

model::Status predict_state(const model::Params& P, model::Reduction red, double payload,
                            double theta_phi, const JointState& a, const Vec4& tau, double dt,
                            model::KinData& kd, JointState& out) {
  Vec4 acc;
  model::Status st = model_acceleration(P, red, payload, theta_phi, a, tau, kd, acc);
  if (!st.ok()) return st;
  JointState mid;
  mid.q = a.q + (0.5 * dt) * a.qd;
  mid.qd = a.qd + (0.5 * dt) * acc;
  st = model_acceleration(P, red, payload, theta_phi, mid, tau, kd, acc);
  if (!st.ok()) return st;
  out.q = a.q + dt * mid.qd;
  out.qd = a.qd + dt * acc;
  return {};
}

}  // namespace delta::control
