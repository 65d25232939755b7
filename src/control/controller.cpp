#include "delta/control/controller.hpp"

#include <cmath>
#include <limits>

namespace delta::control {
namespace {

using canopen::cia402::State;

bool finite_pos(double v) { return std::isfinite(v); }

bool positive(double v) { return std::isfinite(v) && v > 0.0; }

// Bits of Controller::limit_active_ (edge detection of persistent conditions).
constexpr std::uint32_t kVelBit = 0;
constexpr std::uint32_t kTorqueBit = 4;
constexpr std::uint32_t kStepBit = 8;
constexpr std::uint32_t kPosBit = 12;
constexpr std::uint32_t kNanBit = 16;
constexpr std::uint32_t kStartBit = 20;
constexpr std::uint32_t kActualBit = 21;
constexpr std::uint32_t kEndBit = 22;

/// Constant-acceleration prediction of a sample by dt.
model::CartesianSample advance(const model::CartesianSample& s, double dt) {
  model::CartesianSample o = s;
  o.t = s.t + dt;
  o.p = s.p + s.pd * dt + 0.5 * dt * dt * s.pdd;
  o.pd = s.pd + s.pdd * dt;
  o.phi = s.phi + s.phid * dt + 0.5 * dt * dt * s.phidd;
  o.phid = s.phid + s.phidd * dt;
  return o;
}

/// Constant-jerk prediction of a sample by dt: jerk j [m/s^3], fourth axis jphi [rad/s^3].
model::CartesianSample advance(const model::CartesianSample& s, double dt, const Vec3& j, double jphi) {
  model::CartesianSample o = advance(s, dt);
  const double c2 = 0.5 * dt * dt, c3 = dt * dt * dt / 6.0;
  o.p += c3 * j;
  o.pd += c2 * j;
  o.pdd += dt * j;
  o.phi += c3 * jphi;
  o.phid += c2 * jphi;
  o.phidd += dt * jphi;
  return o;
}

}  // namespace

const char* interpolation_name(CspInterpolation m) {
  switch (m) {
    case CspInterpolation::Linear: return "linear";
    case CspInterpolation::Cubic: return "cubic";
    case CspInterpolation::Hold: return "hold";
  }
  return "?";
}

std::uint32_t knot_lead_cycles(const ControllerConfig& c, std::size_t drive) {
  if (is_cst(c.mode) || drive >= kDrives || !c.delay_compensation) return 0;
  switch (c.interpolation[drive]) {
    case CspInterpolation::Hold: return 0;
    case CspInterpolation::Linear: return 1;
    case CspInterpolation::Cubic: return c.velocity_offset_mapped[drive] ? 1 : 2;
  }
  return 1;
}

const char* validate(const ControllerConfig& c) {
  if (!positive(c.period)) return "control period must be finite and > 0";
  if (!std::isfinite(c.payload_rate) || c.payload_rate < 0.0) return "payload_rate must be finite and >= 0";
  if (!std::isfinite(c.payload) || c.payload < 0.0 || c.payload > c.max_payload)
    return "payload must be finite, >= 0 and <= max_payload";
  const auto& L = c.limits.joint;
  for (int j = 0; j < 4; ++j) {
    if (!(finite_pos(L.q_min[j]) && finite_pos(L.q_max[j]) && L.q_min[j] < L.q_max[j]))
      return "joint limits: q_min < q_max, both finite";
    if (!positive(L.qd_max[j])) return "joint velocity limit must be finite and > 0";
    if (!positive(L.tau_max[j])) return "torque limit must be finite and > 0";
    // entries < 0 are derived from the loop delay (kDerivedGain)
    if (!(c.pd.kp.allFinite() && c.pd.kd.allFinite() && c.ct.kp.allFinite() && c.ct.kd.allFinite()))
      return "gains must be finite";
  }
  if (c.feedback_age_cycles + c.setpoint_lead_cycles > kMaxPredictionCycles)
    return "feedback_age_cycles + setpoint_lead_cycles must be <= 8";
  const auto& W = c.limits.workspace;
  for (int i = 0; i < 3; ++i)
    if (!(finite_pos(W.box_min[i]) && finite_pos(W.box_max[i]) && W.box_min[i] < W.box_max[i]))
      return "workspace box: min < max, both finite";
  if (!positive(W.radius)) return "workspace radius must be finite and > 0";
  if (!(W.phi_min < W.phi_max)) return "workspace phi_min < phi_max";
  const auto& E = c.payload_estimation;
  if (!positive(E.time_constant)) return "payload estimation time constant must be finite and > 0";
  if (!(std::isfinite(E.min_information) && E.min_information >= 0.0))
    return "payload estimation min_information must be finite and >= 0";
  if (!std::isfinite(E.min_speed)) return "payload estimation min_speed must be finite";
  if (!positive(c.stop.decel) || !positive(c.stop.phi_decel)) return "stop decelerations must be > 0";
  if (c.stop.stale_cycles < 1) return "stale_cycles must be >= 1";
  if (c.feedback_timeout_cycles < 1) return "feedback_timeout_cycles must be >= 1";
  if (!positive(c.start_position_tolerance) || !positive(c.start_phi_tolerance) ||
      !positive(c.start_speed_max))
    return "start tolerances must be > 0";
  const auto& M = c.monitor;
  if (!positive(M.v_max) || !positive(M.a_max) || !positive(M.phid_max) || !positive(M.phidd_max))
    return "pose stream bounds must be > 0";
  if (M.counter_modulus != 256 && M.counter_modulus != 65536)
    return "pose counter modulus must be 256 or 65536";
  return nullptr;
}

Controller::Controller(const model::Params& P, const ControllerConfig& cfg) : P_(P), cfg_(cfg) {
  cfg_.monitor.period = cfg_.period;
  cfg_.monitor.workspace = cfg_.limits.workspace;
  monitor_ = PoseMonitor(cfg_.monitor);
  payload_.reset(cfg_.payload);
  payload_.set_rate(cfg_.payload_rate);
  derive_gains();
  estimator_.configure(cfg_.payload_estimation, cfg_.period, cfg_.max_payload, P_.raw.friction);
  estimator_.reset(cfg_.payload);
  adapt_target_ = cfg_.payload;
  payload_est_.store(cfg_.payload_estimation.mode == PayloadEstimation::Off ? std::numeric_limits<double>::quiet_NaN()
                                                                            : estimator_.estimate(),
                     std::memory_order_relaxed);
  // The estimate's instant: a SYNC, that at which the cranks' targets are reached (CSP
  // timing; hold drives and CST: the act time).
  instant_lead_ = cfg_.delay_compensation ? cfg_.setpoint_lead_cycles + knot_lead_cycles(cfg_, 0) : kPoseLeadCycles;
}

void Controller::estimate_payload(const CycleInput& in, const JointState& a) {
  if (cfg_.payload_estimation.mode == PayloadEstimation::Off) return;
  const bool adapt = cfg_.payload_estimation.mode == PayloadEstimation::Adapt;
  // adapt: a payload the operator set (deltactl payload KG) is where the estimate starts.
  const double target = payload_.target();
  if (adapt && target != adapt_target_) {
    estimator_.reset(target);
    adapt_target_ = target;
    payload_est_.store(estimator_.estimate(), std::memory_order_relaxed);
  }
  // The feedback of this cycle was sampled at t(k - age): the target computed for that
  // instant came from cycle k - age - instant_lead_.
  const std::uint64_t back = cfg_.feedback_age_cycles + instant_lead_;
  const std::uint64_t k = stats_.cycles;
  if (k <= back) return;
  const ModelInstant& e = instants_[(k - back) % kInstants];
  if (!e.valid || e.cycle != k - back) return;
  Vec3 tau;
  for (int i = 0; i < 3; ++i) {
    const DriveFeedback& d = in.drives[static_cast<std::size_t>(i)];
    if (!d.fresh) return;
    tau[i] = d.torque;
  }
  const bool updated = estimator_.update(e.y, tau - e.tau0, a.qd.head<3>());
  payload_est_.store(estimator_.estimate(), std::memory_order_relaxed);
  // adapt: the belief follows the estimate at control.payload_rate, the ramp an operator's
  // payload change takes (unless the operator set one in the meantime).
  if (updated && adapt && payload_.target() == target) {
    adapt_target_ = estimator_.estimate();
    payload_.set_target(adapt_target_);
  }
}

void Controller::derive_gains() {
  const double T = cfg_.period;
  const auto H = static_cast<double>(cfg_.feedback_age_cycles + cfg_.setpoint_lead_cycles);
  // Compensated: what remains is the zero-order hold of one period (T / 2). Not: the
  // feedback age and the setpoint lead, plus the hold.
  loop_delay_ = cfg_.delay_compensation ? 0.5 * T : (H + 0.5) * T;
  const CtGains ct = ct_gains_for_delay(loop_delay_);
  // PD gains need the inertia each joint sees: M of the model at the workspace centre on
  // the axis (or, if that is out of reach, at the cranks' zero), with the initial payload.
  PdGains pd;  // fall-back when the model has no regular reference pose
  pd.kp = Vec4(4000.0, 4000.0, 4000.0, 20.0);
  pd.kd = Vec4(60.0, 60.0, 60.0, 0.3);
  const auto& W = cfg_.limits.workspace;
  Vec3 p_ref(0.0, 0.0, 0.5 * (W.box_min.z() + W.box_max.z()));
  model::KinData kd;
  bool ok = model::inverse_kinematics(P_, p_ref, kd).ok();
  if (!ok && model::forward_kinematics(P_, Vec3::Zero(), p_ref).ok())
    ok = model::inverse_kinematics(P_, p_ref, kd).ok();
  if (ok) ok = model::differential_kinematics(P_, Vec3::Zero(), Vec3::Zero(), kd).ok();
  if (ok) {
    const model::MassModel mm = model::mass_model(P_, cfg_.reduction, cfg_.payload, p_ref);
    Mat3 M;
    Vec3 h;
    if (model::joint_space_model(P_, mm, kd, M, h).ok() && M.allFinite())
      pd = pd_gains_for_delay(loop_delay_, M, mm.Theta_Tphi);
  }
  for (int j = 0; j < 4; ++j) {
    if (cfg_.ct.kp[j] < 0.0) cfg_.ct.kp[j] = ct.kp[j];
    if (cfg_.ct.kd[j] < 0.0) cfg_.ct.kd[j] = ct.kd[j];
    if (cfg_.pd.kp[j] < 0.0) cfg_.pd.kp[j] = pd.kp[j];
    if (cfg_.pd.kd[j] < 0.0) cfg_.pd.kd[j] = pd.kd[j];
  }
}

bool Controller::set_payload(double kg) noexcept {
  if (!std::isfinite(kg) || kg < 0.0 || kg > cfg_.max_payload) return false;
  payload_.set_target(kg);
  return true;
}

void Controller::emit(EventCode c, CycleOutput& out, int index, double value) {
  out.events.push(c, index, value);
  const auto i = static_cast<std::size_t>(c);
  if (i < stats_.event_counts.size()) ++stats_.event_counts[i];
}

void Controller::emit_edge(EventCode c, std::uint32_t& active, std::uint32_t bit, bool now,
                           CycleOutput& out, int index, double value) {
  const std::uint32_t m = 1u << bit;
  if (now && !(active & m)) emit(c, out, index, value);
  if (now)
    active |= m;
  else
    active &= ~m;
}

void Controller::enter(SupervisorState s, CycleOutput& out) {
  if (s == state_) return;
  emit(EventCode::StateChanged, out, static_cast<int>(state_), static_cast<double>(s));
  state_ = s;
  state_cycles_ = 0;
  if (s == SupervisorState::Enabling) latched_.fill(false);
}

void Controller::fault(Reaction r, CycleOutput& out) {
  // A Disable reaction (lost feedback) wins over a quick stop requested earlier.
  if (state_ != SupervisorState::Fault || r == Reaction::Disable) reaction_ = r;
  shutdown_pending_ = false;
  enter(SupervisorState::Fault, out);
}

void Controller::begin_stop(CycleOutput& out) {
  stop_from_ = last_cmd_;
  stop_t_ = 0.0;
  enter(SupervisorState::Stopping, out);
}

bool Controller::rest_at(const Vec4& q, model::CartesianSample& s) const {
  Vec3 p;
  if (!model::forward_kinematics(P_, q.head<3>(), p).ok() || !std::isfinite(q[3])) return false;
  s = model::CartesianSample{};
  s.p = p;
  s.phi = q[3];
  return true;
}

bool Controller::hold_here(const Vec4& q) {
  if (!rest_at(q, hold_)) return false;
  last_cmd_ = hold_;
  return true;
}

Vec4 Controller::enabling_positions(const JointState& a, bool& any) const {
  Vec4 q = a.q;
  any = false;
  for (std::size_t j = 0; j < kDrives; ++j)
    if (latched_[j]) {
      const auto i = static_cast<Eigen::Index>(j);
      q[i] = latched_q_[i];
      any = true;
    }
  return q;
}

bool Controller::next_pose(const CycleInput& in, CycleOutput& out, model::CartesianSample& s) {
  PoseMessage src_msg;
  const PoseMessage* msg = nullptr;
  std::uint64_t rx = 0, sync = 0;
  if (source_ != nullptr) {
    const bool have = source_->sample(source_index_++, src_msg);
    emit_edge(EventCode::TrajectoryEnd, limit_active_, kEndBit, !have, out, -1, 0.0);
    if (have) msg = &src_msg;
  } else if (in.has_pose) {
    msg = &in.pose;
    rx = in.pose_rx_time_ns;
    sync = in.sync_time_ns;
  }
  const PoseCheck c = monitor_.check(msg, rx, sync);
  out.diag.pose_flags = c.flags;
  struct FlagEvent {
    std::uint16_t flag;
    EventCode code;
  };
  static constexpr FlagEvent kMap[] = {
      {kPoseMissing, EventCode::PoseMissing},       {kPoseLate, EventCode::PoseLate},
      {kPoseRepeated, EventCode::PoseRepeated},     {kPoseOutOfOrder, EventCode::PoseOutOfOrder},
      {kPoseSkipped, EventCode::PoseSkipped},       {kPoseJump, EventCode::PoseJump},
      {kPoseNonFinite, EventCode::PoseNonFinite},   {kPoseOutOfWorkspace, EventCode::PoseOutOfWorkspace},
  };
  for (std::uint32_t b = 0; b < sizeof(kMap) / sizeof(kMap[0]); ++b) {
    const bool now = (c.flags & kMap[b].flag) != 0;
    const double v = kMap[b].flag == kPoseLate      ? c.delay_s
                     : kMap[b].flag == kPoseSkipped ? static_cast<double>(c.skipped)
                                                    : 0.0;
    emit_edge(kMap[b].code, pose_active_, b, now, out, -1, v);
  }
  if (!c.usable()) return false;

  s = msg->sample;
  const double dt = cfg_.period;
  // Without derivatives on the stream: backward differences of the poses.
  if (!msg->has_velocity) {
    if (pose_history_ >= 1) {
      s.pd = (s.p - prev_pose_.p) / dt;
      s.phid = (s.phi - prev_pose_.phi) / dt;
    } else {
      s.pd.setZero();
      s.phid = 0.0;
    }
  }
  if (!msg->has_acceleration) {
    if (pose_history_ >= 1) {
      s.pdd = (s.pd - prev_pose_.pd) / dt;
      s.phidd = (s.phid - prev_pose_.phid) / dt;
    } else {
      s.pdd.setZero();
      s.phidd = 0.0;
    }
  }
  prev_pose_ = s;
  if (pose_history_ < 2) ++pose_history_;
  return true;
}

void Controller::disabled_outputs(const JointState& a, CycleOutput& out) {
  LawOutput law;
  law.position = a.q;  // follow the measured position so enabling causes no step
  const GuardReport g = guard_setpoints(cfg_.limits.joint, cfg_.period, a.q, law);
  out.diag.guard = g;
  prev_position_ = law.position;
  for (std::size_t j = 0; j < kDrives; ++j) {
    auto& d = out.drives[j];
    const auto i = static_cast<Eigen::Index>(j);
    d.mode = is_cst(cfg_.mode) ? canopen::cia402::kModeCst : canopen::cia402::kModeCsp;
    d.position = law.position[i];
    d.velocity_offset = 0.0;
    d.torque_offset = 0.0;
    d.torque = 0.0;
  }
}

model::Status Controller::predict(const JointState& a, double payload, double theta_phi,
                                  const Vec4& qdd_d, JointState& out) {
  const double T = cfg_.period;
  const std::uint32_t H = cfg_.feedback_age_cycles + cfg_.setpoint_lead_cycles;
  JointState x = a;
  // The torques of cycles k-H .. k-1, oldest first: each held for one period (zero
  // before the first cycle was recorded).
  for (std::uint32_t i = 0; i < H; ++i) {
    const std::uint64_t back = H - i;  // cycles ago
    const Vec4 tau = sent_count_ >= back ? sent_torque_[(sent_count_ - back) % kMaxPredictionCycles]
                                         : Vec4::Zero();
    const model::Status st =
        predict_state(P_, cfg_.reduction, payload, theta_phi, x, tau, T, kd_pred_, x);
    if (!st.ok()) return st;
  }
  // On to the middle of the hold interval at the desired acceleration (the torque being
  // computed is what makes it so).
  const double h = 0.5 * T;
  out.q = x.q + h * x.qd + (0.5 * h * h) * qdd_d;
  out.qd = x.qd + h * qdd_d;
  return {};
}

model::CartesianSample Controller::ahead(const model::CartesianSample& s, double dt) const {
  // From the source: sample source_index_ - 1 is s; m periods on is sample + m, half a
  // period between two samples is their quintic Hermite (see look-ahead in the header).
  const double T = cfg_.period;
  if (cfg_.pose_lookahead && from_source_ && source_ != nullptr && dt > 0.0) {
    const double m = dt / T;
    const double whole = std::floor(m + 1e-9);
    const double frac = m - whole;
    const std::uint64_t j = source_index_ - 1 + static_cast<std::uint64_t>(whole);
    PoseMessage a, b;
    if (source_->sample(j, a) && a.has_velocity && a.has_acceleration) {
      if (frac < 1e-9) return a.sample;
      if (source_->sample(j + 1, b) && b.has_velocity && b.has_acceleration)
        return model::hermite5(a.sample, b.sample, T, frac);
    }
  }
  return advance(s, dt, jerk_, phi_jerk_);
}

bool Controller::follow(const model::CartesianSample& s, const JointState& a, CycleOutput& out,
                        LawOutput& law) {
  out.diag.desired = s;
  const double payload = payload_.value();
  const bool comp = cfg_.delay_compensation;
  const bool cst = is_cst(cfg_.mode);
  const double T = cfg_.period;
  // The instants the setpoints belong to, as shifts after the pose's instant t(k+1) (see
  // Timing and CSP timing in the header): the act time t_L, the middle of the period after
  // it, and the knots one, two and three periods on (kAct .. kKnot3 one period apart).
  // Each is evaluated once, when needed.
  enum : std::size_t { kMid, kAct, kKnot, kKnot2, kKnot3, kInstantCount };
  const double act = (static_cast<double>(cfg_.setpoint_lead_cycles) - static_cast<double>(kPoseLeadCycles)) * T;
  const std::array<double, kInstantCount> shift =
      comp ? std::array<double, kInstantCount>{act + 0.5 * T, act, act + T, act + 2.0 * T, act + 3.0 * T}
           : std::array<double, kInstantCount>{};
  std::array<JointTarget, kInstantCount> jx;
  std::array<model::Status, kInstantCount> sx;
  // The payload estimate's instant (instant_lead_): the model there without payload and
  // per kg of it (linear in the payload), for the estimate once the feedback of that
  // instant comes in; taken while kd_des_ is that instant's.
  const std::size_t est_at = kAct + knot_lead_cycles(cfg_, 0);
  Vec3 y_payload;
  bool have_y = false;
  std::uint32_t done = 0;
  auto at = [&](std::size_t i) {
    if ((done & (1u << i)) == 0) {
      sx[i] = joint_target(P_, cfg_.reduction, payload, shift[i] != 0.0 ? ahead(s, shift[i]) : s, kd_des_, jx[i]);
      done |= 1u << i;
      if (i == est_at && sx[i].ok()) have_y = model::payload_torques(P_, kd_des_, y_payload).ok();
    }
    return sx[i].ok();
  };
  // Per drive the instant of its position; it must be valid (the other instants, should
  // they not be, the pose at the edge of reach, fall back to it).
  std::array<std::size_t, kDrives> pos_at{};
  model::Status st{};
  for (std::size_t d = 0; d < kDrives; ++d) {
    pos_at[d] = kAct + knot_lead_cycles(cfg_, d);  // CST: the act time
    if (!cst && comp && cfg_.interpolation[d] == CspInterpolation::Hold) pos_at[d] = kMid;
    if (st.ok() && !at(pos_at[d])) st = sx[pos_at[d]];
  }
  if (!st.ok()) {
    const EventCode c = st.code == model::Code::Singular      ? EventCode::TargetSingular
                        : st.code == model::Code::Unreachable ? EventCode::TargetUnreachable
                                                              : EventCode::PoseNonFinite;
    emit(c, out, st.chain, 0.0);
    return false;
  }
  if (!at(est_at)) have_y = false;
  if (!in_workspace(cfg_.limits.workspace, s.p, s.phi)) {
    emit(EventCode::PoseOutOfWorkspace, out, -1, 0.0);
    return false;
  }
  // The setpoints per drive: CST the act time's position and the middle's feedforward;
  // CSP per its interpolation.
  const bool stream_knots = stream_knot_before_ && (got_pose_ || from_source_);
  stream_knot_before_ = got_pose_ || from_source_;
  JointTarget jt;  // what the drives get: position, velocity offset, torque offset
  for (std::size_t d = 0; d < kDrives; ++d) {
    const auto i = static_cast<Eigen::Index>(d);
    const std::size_t p = pos_at[d];
    const JointTarget& jp = jx[p];
    const JointTarget& jm = at(kMid) ? jx[kMid] : jp;
    jt.q[i] = jp.q[i];
    jt.qd[i] = jp.qd[i];
    jt.qdd[i] = jp.qdd[i];
    jt.tau_ff[i] = jp.tau_ff[i];
    if (cst) continue;
    switch (cfg_.interpolation[d]) {
      case CspInterpolation::Cubic:
        // Cubic drives ramp the torque offset linearly from knot to knot: the chord of tau,
        // off by tau'' s (T - s) / 2. A knot lowered by tau'' T^2 / 12 gives each period's
        // ramp the mean of tau over it (to O(T^4)); tau'' from this knot and its neighbours,
        // while this knot and the last are poses of the stream (not the hold before it, not
        // a stop).
        if (comp && cfg_.torque_ramp_correction && stream_knots && at(p - 1) && at(p + 1))
          jt.tau_ff[i] -= (jx[p + 1].tau_ff[i] - 2.0 * jp.tau_ff[i] + jx[p - 1].tau_ff[i]) / 12.0;
        break;
      case CspInterpolation::Linear:
        // the line's own slope from the target sent before; the torque offset of the middle
        if (comp) jt.qd[i] = (jp.q[i] - prev_position_[i]) / T;
        jt.qdd[i] = jm.qdd[i];
        jt.tau_ff[i] = jm.tau_ff[i];
        break;
      case CspInterpolation::Hold: break;  // all at the middle
    }
  }
  // CST: the feedforward held over the period, at its middle; CSP: what is sent.
  const JointTarget jh = cst ? (at(kMid) ? jx[kMid] : jt) : jt;
  const JointTarget& jm = at(kMid) ? jx[kMid] : jt;
  const auto& L = cfg_.limits.joint;
  for (int j = 0; j < 4; ++j) {
    if (jt.q[j] < L.q_min[j] || jt.q[j] > L.q_max[j]) {
      emit(EventCode::JointLimit, out, j, jt.q[j]);
      return false;
    }
  }
  out.diag.target = jt;
  out.diag.target_hold = jm;
  out.diag.predicted = a;

  const double theta_phi = model::mass_model(P_, cfg_.reduction, payload, s.p).Theta_Tphi;
  JointState x = a;  // the measured state, carried to the middle of the hold interval
  model::Status bad{};  // the model failed at the measured or predicted state
  if (comp && is_cst(cfg_.mode)) {
    bad = predict(a, payload, theta_phi, jh.qdd, x);
    if (!bad.ok()) x = a;
    out.diag.predicted = x;
  }

  switch (cfg_.mode) {
    case ControlMode::CspPosition:
    case ControlMode::CspVelocity:
    case ControlMode::CspTorque: csp_law(cfg_.mode, jh, law); break;
    case ControlMode::CstPd: pd_law(cfg_.pd, jh, x, law); break;
    case ControlMode::CstComputedTorque: {
      Mat3 M;
      Vec3 h;
      const model::Status sa = actual_joint_model(P_, cfg_.reduction, payload, x, kd_act_, M, h);
      if (!sa.ok()) bad = sa;
      if (sa.ok()) {
        computed_torque_law(cfg_.ct, M, h, theta_phi, model::friction_torque(P_.raw.friction, 3, x.qd[3]), jh,
                            x, law);
      } else {
        pd_law(cfg_.pd, jh, x, law);  // no valid model at the (predicted) state this cycle
      }
      break;
    }
  }
  if (is_cst(cfg_.mode))
    emit_edge(EventCode::ActualStateInvalid, limit_active_, kActualBit, !bad.ok(), out, bad.chain, 0.0);
  law.position = jt.q;  // the target position (CSP) acts at the act time
  if (have_y) {
    ModelInstant& e = instants_[stats_.cycles % kInstants];
    e.cycle = stats_.cycles;
    e.valid = true;
    e.y = y_payload;
    e.tau0 = jx[est_at].tau_ff.head<3>() - payload * y_payload;
  }
  return true;
}

void Controller::step(const CycleInput& in, CycleOutput& out) noexcept {
  out.events.clear();
  out.diag = CycleDiagnostics{};
  ++stats_.cycles;
  payload_.step(cfg_.period);  // the belief this cycle uses, ramped toward its target
  ++state_cycles_;

  // Measured state; a drive without fresh, finite feedback keeps its last good value
  // (the feedback watchdog below decides when that has lasted too long).
  JointState a;
  for (std::size_t j = 0; j < kDrives; ++j) {
    const auto i = static_cast<Eigen::Index>(j);
    const auto& d = in.drives[j];
    if (d.fresh && std::isfinite(d.position) && std::isfinite(d.velocity)) {
      last_actual_.q[i] = d.position;
      last_actual_.qd[i] = d.velocity;
    }
    a.q[i] = last_actual_.q[i];
    a.qd[i] = last_actual_.qd[i];
  }
  out.diag.actual = a;
  instants_[stats_.cycles % kInstants].valid = false;  // set again if this cycle follows a target
  estimate_payload(in, a);

  // ---- watchdogs on the drives ---------------------------------------------------
  const bool drives_on = state_ == SupervisorState::Enabling || state_ == SupervisorState::Running ||
                         state_ == SupervisorState::Stopping || state_ == SupervisorState::Stopped;
  const bool moving = state_ == SupervisorState::Running || state_ == SupervisorState::Stopping ||
                      state_ == SupervisorState::Stopped;
  bool quick = false, disable = false;
  for (std::size_t j = 0; j < kDrives; ++j) {
    const auto& d = in.drives[j];
    const bool ok = d.fresh && std::isfinite(d.position) && std::isfinite(d.velocity);
    // Counted only while the drives are on: a pre-operational drive sends no TPDO, and the
    // cycles of the boot must not count against its first feedback once enabling starts.
    stale_feedback_[j] = ok || !drives_on ? 0 : stale_feedback_[j] + 1;
    if (!drives_on) continue;
    const int idx = static_cast<int>(j);
    if (d.state == State::Fault || d.state == State::FaultReactionActive) {
      emit(EventCode::DriveFault, out, idx, static_cast<double>(d.state));
      quick = true;
    } else if (moving && d.state != State::OperationEnabled) {
      emit(EventCode::DriveFault, out, idx, static_cast<double>(d.state));  // dropped out
      quick = true;
    }
    if (!d.heartbeat_ok) {
      emit(EventCode::HeartbeatLost, out, idx, 0.0);
      quick = true;
    }
    if (stale_feedback_[j] > cfg_.feedback_timeout_cycles) {
      emit(EventCode::FeedbackLost, out, idx, static_cast<double>(stale_feedback_[j]));
      disable = true;
    }
  }
  if (disable)
    fault(Reaction::Disable, out);
  else if (quick)
    fault(Reaction::QuickStop, out);

  // ---- state transitions on commands and progress --------------------------------
  // Each command's outcome is decided here, in the state the cycle is in after the
  // watchdogs (a fault found this cycle refuses a start): control/commands.hpp.
  using O = CommandOutcome;
  CommandOutcomes& oc = out.outcome;
  oc = CommandOutcomes{};
  const bool stop_cmd = in.cmd.stop || in.cmd.shutdown;
  bool fault_reset = false;
  switch (state_) {
    case SupervisorState::Idle:
      if (stop_cmd) oc.stop = O::NothingToStop;
      if (in.cmd.start) {
        if (stop_cmd) {
          oc.start = O::StartOverridden;
        } else {
          oc.start = O::Starting;
          enter(SupervisorState::Booting, out);
        }
      }
      break;
    case SupervisorState::Booting:
      if (stop_cmd) {
        oc.stop = O::BootAbandoned;
        enter(SupervisorState::Idle, out);
      } else if (in.boot_failed >= 0) {
        emit(EventCode::BootFailed, out, in.boot_failed);
        fault(Reaction::Disable, out);
      } else if (in.bus_ready) {
        enter(SupervisorState::Enabling, out);
      } else if (state_cycles_ >= cfg_.boot_timeout_cycles) {
        emit(EventCode::BootTimeout, out);
        fault(Reaction::Disable, out);
      }
      if (in.cmd.start) oc.start = stop_cmd ? O::StartOverridden : O::AlreadyStarting;
      break;
    case SupervisorState::Enabling: {
      if (in.cmd.start) oc.start = stop_cmd ? O::StartOverridden : O::AlreadyStarting;
      if (stop_cmd) {
        oc.stop = O::EnableAbandoned;
        enter(SupervisorState::Idle, out);
        break;
      }
      // A drive's position is latched the first cycle it shows operation enabled (with
      // fresh feedback); from then on it holds there (the target below), however long the
      // others take to enable.
      for (std::size_t j = 0; j < kDrives; ++j)
        if (!latched_[j] && in.drives[j].state == State::OperationEnabled && stale_feedback_[j] == 0) {
          latched_[j] = true;
          latched_q_[static_cast<Eigen::Index>(j)] = a.q[static_cast<Eigen::Index>(j)];
        }
      int first_off = -1;
      for (std::size_t j = 0; j < kDrives; ++j)
        if (in.drives[j].state != State::OperationEnabled || stale_feedback_[j] != 0) {
          first_off = static_cast<int>(j);
          break;
        }
      if (first_off < 0) {
        bool any = false;
        if (hold_here(enabling_positions(a, any))) {
          have_first_pose_ = false;
          source_index_ = 0;
          pose_history_ = 0;
          monitor_.reset();
          enter(SupervisorState::Running, out);
        } else {
          emit(EventCode::ActualStateInvalid, out);
          fault(Reaction::QuickStop, out);
        }
      } else if (state_cycles_ >= cfg_.enable_timeout_cycles) {
        emit(EventCode::EnableTimeout, out, first_off, static_cast<double>(in.drives[static_cast<std::size_t>(first_off)].state));
        fault(Reaction::Disable, out);
      }
      break;
    }
    case SupervisorState::Running:
      if (in.cmd.start) oc.start = stop_cmd ? O::StartOverridden : O::AlreadyRunning;
      if (in.cmd.shutdown) shutdown_pending_ = true;
      if (stop_cmd) {
        oc.stop = O::Stopping;
        begin_stop(out);
      }
      break;
    case SupervisorState::Stopping:
      if (in.cmd.start) oc.start = stop_cmd ? O::StartOverridden : O::StartWhileStopping;
      if (stop_cmd) oc.stop = O::AlreadyStopping;
      if (in.cmd.shutdown) shutdown_pending_ = true;
      break;
    case SupervisorState::Stopped:
      if (stop_cmd) oc.stop = O::AlreadyStopped;
      if (in.cmd.shutdown || shutdown_pending_) {
        shutdown_pending_ = false;
        enter(SupervisorState::Idle, out);
        if (in.cmd.start) oc.start = O::StartOverridden;
      } else if (in.cmd.start) {
        if (in.cmd.stop) {
          oc.start = O::StartOverridden;
        } else {
          oc.start = O::Resuming;
          have_first_pose_ = false;
          source_index_ = 0;
          pose_history_ = 0;
          monitor_.reset();
          enter(SupervisorState::Running, out);
        }
      }
      break;
    case SupervisorState::Fault:
      if (in.cmd.start) oc.start = O::StartInFault;
      if (stop_cmd) oc.stop = O::StopInFault;
      if (in.cmd.reset) {
        // A drive that cannot be heard cannot be reset: its heartbeat must come back first.
        bool unheard = false;
        for (const auto& d : in.drives) unheard = unheard || !d.heartbeat_ok;
        if (!disable && !quick && !unheard) {
          oc.reset = O::ResetDone;
          fault_reset = true;
          enter(SupervisorState::Idle, out);
        } else {
          oc.reset = O::ResetRefused;
        }
      }
      break;
  }
  if (in.cmd.reset && oc.reset == O::None) oc.reset = O::NoFault;

  // ---- the target of this cycle --------------------------------------------------
  model::CartesianSample target = hold_;
  bool active = false;
  bool stop_now = false;
  got_pose_ = false;
  from_source_ = false;
  if (state_ == SupervisorState::Running && state_cycles_ == 0) {
    active = true;  // the cycle that entered Running holds; poses are read from the next
  } else if (state_ == SupervisorState::Running) {
    active = true;
    model::CartesianSample s;
    const bool got = next_pose(in, out, s);
    if (!have_first_pose_) {
      target = hold_;
      if (got) {
        const double dist = (s.p - hold_.p).norm();
        const bool ok = dist <= cfg_.start_position_tolerance &&
                        std::abs(s.phi - hold_.phi) <= cfg_.start_phi_tolerance &&
                        s.pd.norm() <= cfg_.start_speed_max;
        emit_edge(EventCode::StartRejected, limit_active_, kStartBit, !ok, out, -1, dist);
        if (ok) {
          have_first_pose_ = true;
          target = s;
          from_source_ = source_ != nullptr;
        }
      }
    } else if (got) {
      target = s;
      got_pose_ = true;
      from_source_ = source_ != nullptr;
    } else if ((out.diag.pose_flags & kPoseBad) != 0) {
      stop_now = true;
    } else if (monitor_.counters().consecutive_unusable >= cfg_.stop.stale_cycles) {
      emit(EventCode::PoseStale, out, -1, static_cast<double>(monitor_.counters().consecutive_unusable));
      stop_now = true;
    } else {
      target = advance(last_cmd_, cfg_.period);  // ride through a short gap
    }
    if (stop_now) begin_stop(out);
  }
  if (state_ == SupervisorState::Stopping) {
    active = true;
    stop_t_ += cfg_.period;
    if (stop_sample(stop_from_, cfg_.stop, stop_t_, target)) {
      hold_ = target;
      emit(EventCode::StopComplete, out);
      enter(SupervisorState::Stopped, out);
    }
  } else if (state_ == SupervisorState::Stopped) {
    active = true;
    target = hold_;
  }
  // Enabling: the drives already enabled hold the positions latched at their enable; the
  // others follow their measured position (their enable causes no step). Every drive gets
  // the feedforward of the robot at rest at these positions (gravity: the torque offset in
  // CSP, the hold torque in CST) from the first cycle of enabling, so it is there in the
  // drive from the instant it enables (a drive that is not enabled ignores it).
  bool enabling_hold = false;
  if (state_ == SupervisorState::Enabling) {
    bool any = false;
    enabling_hold = rest_at(enabling_positions(a, any), target);
    active = enabling_hold;
  }

  // Jerk of the stream from two consecutive stream poses (the half-period advance to the
  // middle of the hold needs it: at the test trajectory's 7700 m/s^3 a constant
  // acceleration would be 15 m/s^2 off after 2 ms); zero for hold, stop and gap targets.
  const bool from_stream = state_ == SupervisorState::Running && have_first_pose_ && got_pose_;
  if (from_stream && prev_from_stream_) {
    jerk_ = (target.pdd - prev_stream_.pdd) / cfg_.period;
    phi_jerk_ = (target.phidd - prev_stream_.phidd) / cfg_.period;
  } else {
    jerk_.setZero();
    phi_jerk_ = 0.0;
  }
  if (!jerk_.allFinite() || !std::isfinite(phi_jerk_)) {
    jerk_.setZero();
    phi_jerk_ = 0.0;
  }
  prev_from_stream_ = from_stream;
  if (from_stream) prev_stream_ = target;

  // ---- model, law, limits ----------------------------------------------------------
  LawOutput law;
  if (active && enabling_hold) {
    if (follow(target, a, out, law)) {
      for (std::size_t j = 0; j < kDrives; ++j) {
        const auto i = static_cast<Eigen::Index>(j);
        // at rest: no velocity offset, whatever slope a linear drive's line from the last
        // target would have (the measured position an unlatched drive follows moves)
        law.velocity_offset[i] = 0.0;
        if (latched_[j]) continue;
        // exactly the measured position, not IK(FK(q)); and no step guard on it: it is
        // where the drive is, whatever the last cycle sent (the boot sent no position)
        law.position[i] = a.q[i];
        prev_position_[i] = a.q[i];
      }
    } else {
      active = false;  // no model at this pose: every drive follows its measured position
    }
  } else if (active) {
    bool ok = follow(target, a, out, law);
    if (!ok && state_ == SupervisorState::Running) {
      begin_stop(out);
      stop_t_ = cfg_.period;
      stop_sample(stop_from_, cfg_.stop, stop_t_, target);
      from_source_ = false;  // the stop's own samples from here on
      ok = follow(target, a, out, law);
    }
    if (!ok) {
      emit(EventCode::StopFallback, out);
      fault(Reaction::QuickStop, out);
      active = false;
    } else {
      last_cmd_ = target;
      if (state_ == SupervisorState::Running && !have_first_pose_) last_cmd_ = hold_;
    }
  }

  if (active) {
    const auto& L = cfg_.limits.joint;
    bool limit_stop = false;
    for (int j = 0; j < 4; ++j) {
      const double qd = out.diag.target.qd[j];
      const bool v_over = std::abs(qd) > L.qd_max[j];
      emit_edge(EventCode::VelocityLimit, limit_active_, kVelBit + static_cast<std::uint32_t>(j), v_over,
                out, j, qd);
      if (v_over && L.velocity_action == LimitAction::Stop) limit_stop = true;
      const double tau = is_cst(cfg_.mode) ? law.torque[j] : law.torque_offset[j];
      const bool t_over = std::abs(tau) > L.tau_max[j];
      emit_edge(EventCode::TorqueLimit, limit_active_, kTorqueBit + static_cast<std::uint32_t>(j), t_over,
                out, j, tau);
      if (t_over && L.torque_action == LimitAction::Stop) limit_stop = true;
    }
    if (limit_stop && state_ == SupervisorState::Running) begin_stop(out);

    const GuardReport g = guard_setpoints(L, cfg_.period, prev_position_, law);
    out.diag.guard = g;
    if (g.any()) ++stats_.guard_interventions;
    for (int j = 0; j < 4; ++j) {
      const auto bit = static_cast<std::uint8_t>(1u << j);
      const auto u = static_cast<std::uint32_t>(j);
      emit_edge(EventCode::PositionStepLimit, limit_active_, kStepBit + u, (g.step & bit) != 0, out, j,
                law.position[j]);
      emit_edge(EventCode::JointLimit, limit_active_, kPosBit + u, (g.position & bit) != 0, out, j,
                law.position[j]);
      emit_edge(EventCode::NonFiniteOutput, limit_active_, kNanBit + u, (g.non_finite & bit) != 0, out,
                j, 0.0);
    }
    prev_position_ = law.position;
    for (std::size_t j = 0; j < kDrives; ++j) {
      const auto i = static_cast<Eigen::Index>(j);
      auto& d = out.drives[j];
      d.mode = is_cst(cfg_.mode) ? canopen::cia402::kModeCst : canopen::cia402::kModeCsp;
      d.position = law.position[i];
      d.velocity_offset = law.velocity_offset[i];
      d.torque_offset = law.torque_offset[i];
      d.torque = law.torque[i];
    }
    out.diag.tau_command = is_cst(cfg_.mode) ? law.torque : law.torque_offset;
    if (g.non_finite != 0) {  // cannot happen with finite inputs: stop, output nothing live
      fault(Reaction::QuickStop, out);
      disabled_outputs(a, out);
    }
  } else {
    disabled_outputs(a, out);
  }

  // ---- drive commands --------------------------------------------------------------
  DriveCommand cmd = DriveCommand::None;
  switch (state_) {
    case SupervisorState::Idle: cmd = fault_reset ? DriveCommand::FaultReset : DriveCommand::Disable; break;
    case SupervisorState::Booting: cmd = DriveCommand::None; break;
    case SupervisorState::Enabling:
    case SupervisorState::Running:
    case SupervisorState::Stopping:
    case SupervisorState::Stopped: cmd = DriveCommand::Enable; break;
    case SupervisorState::Fault:
      cmd = reaction_ == Reaction::Disable ? DriveCommand::Disable : DriveCommand::QuickStop;
      break;
  }
  for (auto& d : out.drives) d.command = cmd;
  // What the drives will hold from the act time on, for the state prediction.
  Vec4 sent = Vec4::Zero();
  if (is_cst(cfg_.mode) && cmd == DriveCommand::Enable)
    for (std::size_t j = 0; j < kDrives; ++j) sent[static_cast<Eigen::Index>(j)] = out.drives[j].torque;
  sent_torque_[sent_count_ % kMaxPredictionCycles] = sent;
  ++sent_count_;
  out.state = state_;
  out.setpoints_active = state_ == SupervisorState::Running || state_ == SupervisorState::Stopping ||
                         state_ == SupervisorState::Stopped;
  out.diag.payload_est = payload_est_.load(std::memory_order_relaxed);
  out.diag.payload_belief = payload_.value();
}

}  // namespace delta::control
