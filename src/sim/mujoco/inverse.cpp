#include "delta/sim/mujoco/inverse.hpp"

#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>
#include <cstring>
#include <string>

#include "delta/model/dynamics.hpp"
#include "frames.hpp"

namespace delta::sim::mujoco {
namespace {

using detail::Mat3;
using detail::Vec3;
using Quat = Eigen::Quaterniond;

Quat body_quat(const mjModel* m, int b) {
  const mjtNum* q = m->body_quat + 4 * b;
  return Quat(q[0], q[1], q[2], q[3]);
}

void put_quat(mjtNum* dst, const Quat& q) {
  dst[0] = q.w();
  dst[1] = q.x();
  dst[2] = q.y();
  dst[3] = q.z();
}

void put3(mjtNum* dst, const Vec3& v) {
  dst[0] = v.x();
  dst[1] = v.y();
  dst[2] = v.z();
}

/// Angular velocity and acceleration of a segment s(t) (perpendicular part, no spin):
/// w = s x sd / |s|^2, wd = s x sdd / |s|^2 - 2 (s . sd) / |s|^2 w.
void segment_rates(const Vec3& s, const Vec3& sd, const Vec3& sdd, Vec3& w, Vec3& wd) {
  const double L2 = s.squaredNorm();
  w = s.cross(sd) / L2;
  wd = s.cross(sdd) / L2 - (2.0 * s.dot(sd) / L2) * w;
}

int joint_id(const mjModel* m, const std::string& name, std::string& err) {
  const int id = mj_name2id(m, mjOBJ_JOINT, name.c_str());
  if (id < 0) err = "MJCF has no joint '" + name + "'";
  return id;
}

int body_id(const mjModel* m, const std::string& name, std::string& err) {
  const int id = mj_name2id(m, mjOBJ_BODY, name.c_str());
  if (id < 0) err = "MJCF has no body '" + name + "'";
  return id;
}

}  // namespace

struct ConstrainedInverse::Workspace {
  MatA A;
  VecF f;
  VecX x;
  // Column-pivoting QR: of a consistent system it returns an exact solution even when
  // the rigid model's redundant parallelogram rods make lambda non-unique; tau is
  // unique (no null vector of A moves tau), so any exact solution has the right tau.
  // (Eigen's CompleteOrthogonalDecomposition::solve allocates when rank-deficient.)
  Eigen::ColPivHouseholderQR<MatA> qr;
  Workspace(int rows, int cols) : A(rows, cols), f(rows), x(cols), qr(rows, cols) {}
};

std::unique_ptr<ConstrainedInverse> ConstrainedInverse::create(const model::Params& P,
                                                               const ModelSpec& spec,
                                                               std::string& err) {
  std::string xml;
  if (!make_mjcf(P, spec, xml, err)) return nullptr;
  return from_xml(P, spec, xml, err);
}

std::unique_ptr<ConstrainedInverse> ConstrainedInverse::from_xml(const model::Params& P,
                                                                 const ModelSpec& spec,
                                                                 const std::string& xml,
                                                                 std::string& err) {
  // Compile from memory through a virtual file system (the struct is large: heap).
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* fname = "delta.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), fname, static_cast<int>(xml.size())) != 0) {
    err = "cannot create the MJCF in MuJoCo's virtual file system";
    return nullptr;
  }
  const int idx = mj_findFileVFS(vfs.get(), fname);
  std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char msg[1000] = "";
  mjModel* m = mj_loadXML(fname, vfs.get(), msg, sizeof msg);
  mj_deleteVFS(vfs.get());
  if (m == nullptr) {
    err = std::string("MuJoCo rejected the MJCF: ") + msg;
    return nullptr;
  }
  std::unique_ptr<ConstrainedInverse> ci(new ConstrainedInverse());
  ci->P_ = P;
  ci->spec_ = spec;
  ci->m_ = m;
  ci->d_ = mj_makeData(m);
  if (ci->d_ == nullptr) {
    err = "mj_makeData failed";
    return nullptr;
  }
  if (!ci->init(err)) return nullptr;
  return ci;
}

ConstrainedInverse::~ConstrainedInverse() {
  if (d_ != nullptr) mj_deleteData(d_);
  if (m_ != nullptr) mj_deleteModel(m_);
}

bool ConstrainedInverse::init(std::string& err) {
  const bool rigid = spec_.kind == BodyModel::Rigid;
  platform_body_ = body_id(m_, Names::platform, err);
  if (platform_body_ < 0) return false;
  for (int k = 0; k < 3; ++k) {
    const int j = joint_id(m_, Names::platform_slide[k], err);
    if (j < 0) return false;
    plat_qpos_[k] = m_->jnt_qposadr[j];
    plat_dof_[k] = m_->jnt_dofadr[j];
  }
  nrod_ = rigid ? 2 : 1;
  rod_offset_[0] = rigid ? -0.5 * spec_.rigid.parallelogram_width : 0.0;
  rod_offset_[1] = rigid ? 0.5 * spec_.rigid.parallelogram_width : 0.0;
  for (int i = 0; i < 3; ++i) {
    const int j = joint_id(m_, Names::crank_joint[i], err);
    if (j < 0) return false;
    crank_qpos_[i] = m_->jnt_qposadr[j];
    crank_dof_[i] = m_->jnt_dofadr[j];
    crank_body_[i] = body_id(m_, Names::crank[i], err);
    if (crank_body_[i] < 0) return false;
    for (int r = 0; r < nrod_; ++r) {
      // appended, not "_" + std::to_string(r): GCC 12 at -O3 reports a false -Wrestrict
      // overlap for a literal prepended to a temporary string
      std::string suffix = std::to_string(i);
      if (rigid) {
        suffix += '_';
        suffix += std::to_string(r);
      }
      const int b = joint_id(m_, "ball" + suffix, err);
      if (b < 0) return false;
      rod_qpos_[i][r] = m_->jnt_qposadr[b];
      rod_dof_[i][r] = m_->jnt_dofadr[b];
      rod_body_[i][r] = body_id(m_, "rod" + suffix, err);
      if (rod_body_[i][r] < 0) return false;
    }
  }
  if (has_shaft(spec_) && rigid) {
    shaft_body_ = body_id(m_, Names::shaft, err);
    int j = joint_id(m_, "shaft_ball", err);
    if (shaft_body_ < 0 || j < 0) return false;
    sball_qpos_ = m_->jnt_qposadr[j];
    sball_dof_ = m_->jnt_dofadr[j];
    if ((j = joint_id(m_, "shaft_com_slide", err)) < 0) return false;
    scom_qpos_ = m_->jnt_qposadr[j];
    scom_dof_ = m_->jnt_dofadr[j];
    if ((j = joint_id(m_, "shaft_tip_slide", err)) < 0) return false;
    stip_qpos_ = m_->jnt_qposadr[j];
    stip_dof_ = m_->jnt_dofadr[j];
  } else if (has_shaft(spec_)) {
    shaft_body_ = body_id(m_, Names::shaft_mid, err);
    if (shaft_body_ < 0) return false;
    static constexpr const char* mid_slide[3] = {"sx", "sy", "sz"};
    for (int k = 0; k < 3; ++k) {
      const int j = joint_id(m_, mid_slide[k], err);
      if (j < 0) return false;
      mid_qpos_[k] = m_->jnt_qposadr[j];
      mid_dof_[k] = m_->jnt_dofadr[j];
    }
  }
  if (m_->nu != 3) {
    err = "MJCF must have exactly the three crank motors";
    return false;
  }
  if (m_->opt.jacobian != mjJAC_DENSE) {
    err = "MJCF must use a dense constraint Jacobian";
    return false;
  }
  // MuJoCo keeps the mass-matrix entries of "simple" bodies (e.g. the platform on its
  // slides) constant from qpos0 (dof_M0) and skips them in mj_crb. The point-mass
  // model changes body_mass per pose, so switch that shortcut off.
  for (int k = 0; k < m_->nv; ++k) m_->dof_simplenum[k] = 0;
  for (int b = 0; b < m_->nbody; ++b) m_->body_simple[b] = 0;
  // Equality rows are all active: count them once at the home state.
  mj_forward(m_, d_);
  const int ne = d_->ne;
  if (m_->nv > kMaxDof || m_->nu + ne > kMaxUnknowns) {
    err = "MJCF too large for the solver: nv = " + std::to_string(m_->nv) +
          ", unknowns = " + std::to_string(m_->nu + ne);
    return false;
  }
  ws_ = std::make_unique<Workspace>(m_->nv, m_->nu + ne);
  return true;
}

SolveStatus ConstrainedInverse::set_state(const model::CartesianSample& s) {
  model::KinData kd;
  model::Status st = model::inverse_kinematics(P_, s.p, kd);
  if (st.ok()) st = model::differential_kinematics(P_, s.pd, s.pdd, kd);
  if (!st.ok()) return {SolveCode::Kinematics, st};

  const model::Geometry& g = P_.raw.geometry;
  const bool rigid = spec_.kind == BodyModel::Rigid;
  mjModel* m = m_;
  mjData* d = d_;

  // Pose-dependent shaft split of the point-mass model (eq. 29), as the model does.
  if (!rigid) {
    const double mp = point_platform_mass(P_, spec_, s.p);
    m->body_subtreemass[0] += mp - m->body_mass[platform_body_];
    m->body_mass[platform_body_] = mp;
    m->body_subtreemass[platform_body_] = mp;
    if (shaft_body_ >= 0) {
      const double ms = point_shaft_mass(P_, spec_, s.p);
      m->body_subtreemass[0] += ms - m->body_mass[shaft_body_];
      m->body_mass[shaft_body_] = ms;
      m->body_subtreemass[shaft_body_] = ms;
    }
  }

  for (int k = 0; k < 3; ++k) {
    d->qpos[plat_qpos_[k]] = s.p[k];
    d->qvel[plat_dof_[k]] = s.pd[k];
    d->qacc[plat_dof_[k]] = s.pdd[k];
  }
  for (int i = 0; i < 3; ++i) {
    const double q = kd.q[i], qd = kd.qd[i], qdd = kd.qdd[i];
    d->qpos[crank_qpos_[i]] = q;
    d->qvel[crank_dof_[i]] = qd;
    d->qacc[crank_dof_[i]] = qdd;

    // Crank orientation as MuJoCo composes it: home frame, then the hinge turn.
    const double q0 = m->qpos0[crank_qpos_[i]];
    const Quat qc = body_quat(m, crank_body_[i]) * Quat(Eigen::AngleAxisd(q - q0, Vec3::UnitY()));
    const Vec3 a = qc * Vec3::UnitY();  // drive axis in world
    const Vec3 u = detail::radial(P_, i);
    const Vec3 xc = std::cos(q) * u - std::sin(q) * Vec3::UnitZ();
    const Vec3 tc = -std::sin(q) * u - std::cos(q) * Vec3::UnitZ();  // d xc / dq
    const Vec3 B = detail::axis_point(P_, i) + g.l_a * xc;
    const Vec3 vB = g.l_a * qd * tc;
    const Vec3 aB = g.l_a * (qdd * tc - qd * qd * xc);
    const Vec3 dvec = s.p + g.r_b * u - B;  // C - B, same for both rods of a pair
    const Vec3 dd = s.pd - vB;
    const Vec3 ddd = s.pdd - aB;
    Vec3 w, wd;
    segment_rates(dvec, dd, ddd, w, wd);
    const Mat3 Rr = detail::rod_frame(P_, i, dvec.normalized());
    const Vec3 wrel = Rr.transpose() * (w - qd * a);
    const Vec3 wdrel = Rr.transpose() * (wd - qdd * a + qd * w.cross(a));
    const Quat qr(Rr);
    for (int r = 0; r < nrod_; ++r) {
      const Quat home = qc * body_quat(m, rod_body_[i][r]);
      put_quat(d->qpos + rod_qpos_[i][r], (home.conjugate() * qr).normalized());
      put3(d->qvel + rod_dof_[i][r], wrel);
      put3(d->qacc + rod_dof_[i][r], wdrel);
    }
  }

  if (has_shaft(spec_) && rigid) {
    const Vec3 sv = s.p + Vec3(0.0, 0.0, g.l_TP - g.l_TO);
    Vec3 w, wd;
    segment_rates(sv, s.pd, s.pdd, w, wd);
    const double L = sv.norm();
    const double Ld = sv.dot(s.pd) / L;
    const double Ldd = (s.pd.squaredNorm() + sv.dot(s.pdd)) / L - Ld * Ld / L;
    const Mat3 Rs = detail::shaft_frame(sv / L);
    put_quat(d->qpos + sball_qpos_, (body_quat(m, shaft_body_).conjugate() * Quat(Rs)).normalized());
    put3(d->qvel + sball_dof_, Rs.transpose() * w);
    put3(d->qacc + sball_dof_, Rs.transpose() * wd);
    d->qpos[stip_qpos_] = L;
    d->qvel[stip_dof_] = Ld;
    d->qacc[stip_dof_] = Ldd;
    d->qpos[scom_qpos_] = 0.5 * L;
    d->qvel[scom_dof_] = 0.5 * Ld;
    d->qacc[scom_dof_] = 0.5 * Ldd;
  } else if (has_shaft(spec_)) {
    const Vec3 mid = 0.5 * (s.p + Vec3(0.0, 0.0, g.l_TP + g.l_TO));
    for (int k = 0; k < 3; ++k) {
      d->qpos[mid_qpos_[k]] = mid[k];
      d->qvel[mid_dof_[k]] = 0.5 * s.pd[k];
      d->qacc[mid_dof_[k]] = 0.5 * s.pdd[k];
    }
  }

  mj_fwdPosition(m, d);
  mj_fwdVelocity(m, d);
  return {};
}

SolveStatus ConstrainedInverse::solve(const model::CartesianSample& s, model::Vec3& tau) {
  const SolveStatus st = set_state(s);
  if (!st.ok()) return st;
  const int nv = m_->nv, nu = m_->nu;
  const int ne = static_cast<int>(ws_->A.cols()) - nu;
  Workspace& w = *ws_;
  // f = M qacc + c(q, qd) - passive
  mj_mulM(m_, d_, w.f.data(), d_->qacc);
  for (int r = 0; r < nv; ++r) w.f[r] += d_->qfrc_bias[r] - d_->qfrc_passive[r];
  // A = [actuator_moment^T | efc_J(equality rows)^T]; both stored row-major.
  for (int k = 0; k < nu; ++k)
    for (int r = 0; r < nv; ++r) w.A(r, k) = d_->actuator_moment[k * nv + r];
  for (int e = 0; e < ne; ++e)
    for (int r = 0; r < nv; ++r) w.A(r, nu + e) = d_->efc_J[e * nv + r];
  w.qr.compute(w.A);
  w.x = w.qr.solve(w.f);
  const double fn = w.f.norm();
  residual_ = (w.A * w.x - w.f).norm() / (fn > 1.0 ? fn : 1.0);
  tau = w.x.head<3>();
  if (!std::isfinite(tau[0]) || !std::isfinite(tau[1]) || !std::isfinite(tau[2]))
    return {SolveCode::NonFinite, {}};
  return {};
}

double ConstrainedInverse::constraint_violation() const {
  double v = 0.0;
  for (int e = 0; e < d_->ne; ++e) v = std::fmax(v, std::fabs(d_->efc_pos[e]));
  return v;
}

double ConstrainedInverse::constraint_velocity() const {
  double v = 0.0;
  const int nv = m_->nv;
  for (int e = 0; e < d_->ne; ++e) {
    double s = 0.0;
    for (int r = 0; r < nv; ++r) s += d_->efc_J[e * nv + r] * d_->qvel[r];
    v = std::fmax(v, std::fabs(s));
  }
  return v;
}

}  // namespace delta::sim::mujoco
