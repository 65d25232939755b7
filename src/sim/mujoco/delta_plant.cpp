#include "delta/sim/mujoco/delta_plant.hpp"

#include <mujoco/mujoco.h>

#include <cmath>

namespace delta::sim::mujoco {

const char* describe(PlantStatus s) {
  switch (s) {
    case PlantStatus::Ok: return "ok";
    case PlantStatus::NonFiniteTorque: return "a non-finite torque was applied as 0";
    case PlantStatus::Diverged: return "the simulation diverged (bad qpos, qvel or qacc): frozen";
  }
  return "?";
}

std::unique_ptr<DeltaPlant> DeltaPlant::create(const model::Params& P, const DeltaPlantOptions& o,
                                               std::string& err) {
  if (!(o.payload >= 0.0) || !std::isfinite(o.payload)) {
    err = "payload must be a finite mass >= 0 kg";
    return nullptr;
  }
  if (!(o.payload_inertia_phi >= 0.0) || !(o.phi_armature >= 0.0) ||
      !std::isfinite(o.payload_inertia_phi + o.phi_armature)) {
    err = "payload inertia and fourth-axis armature must be finite and >= 0 kg m^2";
    return nullptr;
  }
  for (const double b : o.viscous) {
    if (!(b >= 0.0) || !std::isfinite(b)) {
      err = "viscous friction must be finite and >= 0 N m s/rad";
      return nullptr;
    }
  }
  for (const double c : o.coulomb) {
    if (!(c >= 0.0) || !std::isfinite(c)) {
      err = "Coulomb friction must be finite and >= 0 N m";
      return nullptr;
    }
  }
  if (!(o.smoothing > 0.0) || !std::isfinite(o.smoothing)) {
    err = "friction smoothing must be finite and > 0 rad/s";
    return nullptr;
  }
  for (const double a : o.crank_armature) {
    if (!std::isfinite(a)) {
      err = "crank armature must be finite";
      return nullptr;
    }
  }
  if (!(o.constraint_timeconst >= 0.0) || !(o.tiny_mass > 0.0) || !(o.tiny_inertia > 0.0)) {
    err = "constraint time constant must be >= 0 s, tiny mass and inertia > 0";
    return nullptr;
  }
  if (o.substeps < 1 || o.substeps > 1000) {
    err = "substeps must be 1..1000";
    return nullptr;
  }
  if (!o.initial_pose.allFinite() || !std::isfinite(o.initial_phi)) {
    err = "initial pose must be finite";
    return nullptr;
  }
  std::unique_ptr<DeltaPlant> pl(new DeltaPlant());
  pl->opt_ = o;
  if (!pl->init(P, err)) return nullptr;
  return pl;
}

DeltaPlant::~DeltaPlant() {
  if (d_ != nullptr) mj_deleteData(d_);
}

const mjModel_* DeltaPlant::model() const noexcept { return ci_->model(); }

bool DeltaPlant::init(const model::Params& P, std::string& err) {
  ModelSpec spec;
  spec.kind = BodyModel::Rigid;
  spec.payload = opt_.payload;
  spec.home = opt_.initial_pose;
  spec.rigid = opt_.rigid;
  spec.tiny_mass = opt_.tiny_mass;
  spec.tiny_inertia = opt_.tiny_inertia;
  ci_ = ConstrainedInverse::create(P, spec, err);
  if (!ci_) {
    err = "rigid MuJoCo model at the initial pose: " + err;
    return false;
  }
  mjModel* m = ci_->model();
  for (int i = 0; i < 3; ++i) {
    const int j = mj_name2id(m, mjOBJ_JOINT, Names::crank_joint[i]);
    const int k = mj_name2id(m, mjOBJ_JOINT, Names::platform_slide[i]);
    if (j < 0 || k < 0) {
      err = "rigid MJCF without crank or platform joints";
      return false;
    }
    crank_qpos_[i] = m->jnt_qposadr[j];
    crank_dof_[i] = m->jnt_dofadr[j];
    plat_qpos_[i] = m->jnt_qposadr[k];
    plat_dof_[i] = m->jnt_dofadr[k];
    if (opt_.crank_armature[static_cast<std::size_t>(i)] >= 0.0)
      m->dof_armature[crank_dof_[i]] = opt_.crank_armature[static_cast<std::size_t>(i)];
    m->dof_damping[crank_dof_[i]] = opt_.viscous[static_cast<std::size_t>(i)];
  }
  // The telescope slider (tiny_mass, a point that moves exactly with the platform
  // joint) and the shaft's base body (at the fixed ball centre) are regularisation, not
  // robot: take the slider's mass off the platform so the moving mass stays m_P + payload.
  const int pb = mj_name2id(m, mjOBJ_BODY, Names::platform);
  const int tb = mj_name2id(m, mjOBJ_BODY, Names::shaft_tip);
  if (pb < 0 || tb < 0 || !(m->body_mass[pb] > 2.0 * m->body_mass[tb])) {
    err = "rigid MJCF: platform lighter than twice the tiny mass, or no telescope slider";
    return false;
  }
  m->body_mass[pb] -= m->body_mass[tb];
  m->body_subtreemass[pb] -= m->body_mass[tb];
  m->body_subtreemass[0] -= m->body_mass[tb];
  platform_body_ = pb;
  payload_ = opt_.payload;
  m->opt.integrator = mjINT_RK4;
  // energy() evaluates the energy on demand: no mjENBL_ENERGY work in every RK4 stage
  d_ = mj_makeData(m);
  if (d_ == nullptr) {
    err = "mj_makeData failed";
    return false;
  }
  J_phi_ = P.raw.inertia.Theta_Tphi + opt_.payload_inertia_phi + opt_.phi_armature;
  if (!(J_phi_ > 0.0)) J_phi_ = 1e-9;  // a fourth axis without inertia: keep it integrable
  model::CartesianSample s;
  s.p = opt_.initial_pose;
  s.phi = opt_.initial_phi;
  const SolveStatus st = set_state(s);
  if (!st.ok()) {
    err = std::string("initial pose: ") + model::describe(st.kin.code);
    return false;
  }
  return true;
}

int DeltaPlant::bad_state_warnings() const noexcept {
  return d_->warning[mjWARN_BADQPOS].number + d_->warning[mjWARN_BADQVEL].number +
         d_->warning[mjWARN_BADQACC].number;
}

SolveStatus DeltaPlant::set_state(const model::CartesianSample& s) noexcept {
  const SolveStatus st = ci_->set_state(s);
  if (!st.ok()) return st;
  const mjModel* m = ci_->model();
  const mjData* src = ci_->data();
  mj_resetData(m, d_);
  for (int k = 0; k < m->nq; ++k) d_->qpos[k] = src->qpos[k];
  for (int k = 0; k < m->nv; ++k) d_->qvel[k] = src->qvel[k];
  phi_ = s.phi;
  phid_ = s.phid;
  tau_ = {};
  time_ = 0.0;
  drift_ = 0.0;
  steps_ = 0;
  status_ = PlantStatus::Ok;
  warn0_ = bad_state_warnings();
  return {};
}

void DeltaPlant::step(double dt, const double* joint_torque_Nm) noexcept {
  if (!(dt > 0.0) || status_ == PlantStatus::Diverged) return;
  mjModel* m = ci_->model();
  for (std::size_t k = 0; k < kAxes; ++k) {
    double t = joint_torque_Nm[k];
    if (!std::isfinite(t)) {
      t = 0.0;
      status_ = PlantStatus::NonFiniteTorque;
    }
    tau_[k] = t;
  }
  for (int i = 0; i < 3; ++i) d_->ctrl[i] = tau_[static_cast<std::size_t>(i)];
  if (braked_[0] && braked_[1] && braked_[2] && braked_[3]) {
    // Every axis braked: the robot stands still (no MuJoCo step to spend on that).
    for (int k = 0; k < m->nv; ++k) d_->qvel[k] = 0.0;
    phid_ = 0.0;
    time_ += dt;
    return;
  }
  // The brakes: friction loss on the braked cranks' hinges for these steps only (the model
  // is the inverse's too, which must not see them).
  for (int i = 0; i < 3; ++i)
    m->dof_frictionloss[crank_dof_[i]] = braked_[static_cast<std::size_t>(i)] ? kBrakeTorque : 0.0;

  // The cranks, platform, rods and shaft: MuJoCo.
  const double h = dt / opt_.substeps;
  if (h != h_) {
    m->opt.timestep = h;
    const double tc = opt_.constraint_timeconst > 0.0 ? opt_.constraint_timeconst : 2.0 * h;
    for (int e = 0; e < m->neq; ++e) m->eq_solref[mjNREF * e] = tc;
    // The brakes' friction as stiff as the closing constraints.
    for (int i = 0; i < 3; ++i) {
      const int dof = crank_dof_[i];
      m->dof_solref[mjNREF * dof] = tc;
      m->dof_solref[mjNREF * dof + 1] = 1.0;
      if (m->neq > 0)
        for (int k = 0; k < mjNIMP; ++k) m->dof_solimp[mjNIMP * dof + k] = m->eq_solimp[k];
    }
    h_ = h;
  }
  auto coulomb = [&](std::size_t j, double qd) {
    const double c = opt_.coulomb[j];
    return c != 0.0 ? c * std::tanh(qd / opt_.smoothing) : 0.0;
  };
  for (int n = 0; n < opt_.substeps; ++n) {
    for (int i = 0; i < 3; ++i) {
      const int v = crank_dof_[i];
      d_->qfrc_applied[v] = -coulomb(static_cast<std::size_t>(i), d_->qvel[v] + 0.5 * h * d_->qacc[v]);
    }
    mj_step(m, d_);
    ++steps_;
    // efc_pos belongs to the state at the start of this step (RK4's first stage).
    for (int e = 0; e < d_->ne; ++e) drift_ = std::fmax(drift_, std::fabs(d_->efc_pos[e]));
  }
  for (int i = 0; i < 3; ++i) m->dof_frictionloss[crank_dof_[i]] = 0.0;
  if (bad_state_warnings() != warn0_) {
    // MuJoCo has reset the data to the initial pose: that is not the robot's motion.
    status_ = PlantStatus::Diverged;
    return;
  }

  // The fourth axis: J phidd + b phid = tau - Coulomb, exact for both held over dt (the
  // Coulomb term at the speed expected in the middle of the step).
  const double b = opt_.viscous[3];
  const double mid = phid_ + 0.5 * dt * (tau_[3] - b * phid_ - coulomb(3, phid_)) / J_phi_;
  const double u = tau_[3] - coulomb(3, mid);
  if (braked_[3]) {
    phid_ = 0.0;
  } else if (b > 0.0) {
    const double a = b / J_phi_;
    const double v_inf = u / b;
    const double em1 = std::expm1(-a * dt);
    const double dv = phid_ - v_inf;
    phi_ += v_inf * dt - dv * em1 / a;
    phid_ = v_inf + dv * (1.0 + em1);
  } else {
    const double acc = u / J_phi_;
    phi_ += phid_ * dt + 0.5 * acc * dt * dt;
    phid_ += acc * dt;
  }
  time_ += dt;
}

bool DeltaPlant::set_payload(double kg) noexcept {
  if (!(kg >= 0.0) || !std::isfinite(kg)) return false;
  mjModel* m = ci_->model();
  const double dm = kg - payload_;
  m->body_mass[platform_body_] += dm;
  for (int b = platform_body_; b >= 0; b = b == 0 ? -1 : m->body_parentid[b]) m->body_subtreemass[b] += dm;
  payload_ = kg;
  return true;
}

bool DeltaPlant::set_brake(std::size_t axis, bool engaged) noexcept {
  if (axis >= kAxes) return false;
  braked_[axis] = engaged;
  return true;
}

drives::JointState DeltaPlant::joint(std::size_t axis) const noexcept {
  if (axis < 3) {
    const auto i = static_cast<int>(axis);
    return {d_->qpos[crank_qpos_[i]], d_->qvel[crank_dof_[i]]};
  }
  if (axis == 3) return {phi_, phid_};
  return {};
}

model::Vec3 DeltaPlant::platform_position() const noexcept {
  return {d_->qpos[plat_qpos_[0]], d_->qpos[plat_qpos_[1]], d_->qpos[plat_qpos_[2]]};
}

model::Vec3 DeltaPlant::platform_velocity() const noexcept {
  return {d_->qvel[plat_dof_[0]], d_->qvel[plat_dof_[1]], d_->qvel[plat_dof_[2]]};
}

double DeltaPlant::constraint_violation() noexcept {
  mj_fwdPosition(ci_->model(), d_);
  double v = 0.0;
  for (int e = 0; e < d_->ne; ++e) v = std::fmax(v, std::fabs(d_->efc_pos[e]));
  return v;
}

double DeltaPlant::energy() noexcept {
  // MuJoCo computes energies only with mjENBL_ENERGY set; set it for this evaluation
  // only, so the RK4 stages of step() do not pay for it.
  mjModel* m = ci_->model();
  m->opt.enableflags |= mjENBL_ENERGY;
  mj_fwdPosition(m, d_);
  mj_energyPos(m, d_);
  mj_energyVel(m, d_);
  m->opt.enableflags &= ~mjENBL_ENERGY;
  return d_->energy[0] + d_->energy[1] + 0.5 * J_phi_ * phid_ * phid_;
}

double DeltaPlant::applied_torque(std::size_t axis) const noexcept {
  return axis < kAxes ? tau_[axis] : 0.0;
}

}  // namespace delta::sim::mujoco
