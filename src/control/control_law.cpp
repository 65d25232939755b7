#include "delta/control/control_law.hpp"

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
  st = model::inverse_dynamics(P, mm, kd, s.phidd, tau);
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

void computed_torque_law(const CtGains& g, const Mat3& M, const Vec3& h, double theta_phi,
                         const JointTarget& d, const JointState& a, LawOutput& out) {
  const Vec4 e = d.q - a.q;
  const Vec4 ed = d.qd - a.qd;
  const Vec4 v = d.qdd + g.kd.cwiseProduct(ed) + g.kp.cwiseProduct(e);
  out.position = d.q;
  out.velocity_offset.setZero();
  out.torque_offset.setZero();
  out.torque.head<3>() = M * v.head<3>() + h;
  out.torque[3] = theta_phi * v[3];
}

}  // namespace delta::control
