#include "delta/control/supervisor.hpp"

#include <algorithm>
#include <cmath>

#include "delta/control/events.hpp"

namespace delta::control {

const char* state_name(SupervisorState s) {
  switch (s) {
    case SupervisorState::Idle: return "idle";
    case SupervisorState::Booting: return "booting";
    case SupervisorState::Enabling: return "enabling";
    case SupervisorState::Running: return "running";
    case SupervisorState::Stopping: return "stopping";
    case SupervisorState::Stopped: return "stopped";
    case SupervisorState::Fault: return "fault";
  }
  return "unknown";
}

const char* command_name(DriveCommand c) {
  switch (c) {
    case DriveCommand::None: return "none";
    case DriveCommand::Disable: return "disable";
    case DriveCommand::Enable: return "enable";
    case DriveCommand::QuickStop: return "quick_stop";
    case DriveCommand::FaultReset: return "fault_reset";
  }
  return "unknown";
}

const char* event_name(EventCode c) {
  switch (c) {
    case EventCode::StateChanged: return "state changed";
    case EventCode::PoseMissing: return "pose missing";
    case EventCode::PoseLate: return "pose late";
    case EventCode::PoseRepeated: return "pose repeated";
    case EventCode::PoseOutOfOrder: return "pose counter went backwards";
    case EventCode::PoseSkipped: return "pose counter skipped";
    case EventCode::PoseJump: return "pose jump beyond velocity/acceleration limits";
    case EventCode::PoseNonFinite: return "pose not finite";
    case EventCode::PoseOutOfWorkspace: return "pose outside the workspace";
    case EventCode::PoseStale: return "pose stream stale";
    case EventCode::StartRejected: return "first pose too far from the robot or too fast";
    case EventCode::TargetUnreachable: return "target unreachable";
    case EventCode::TargetSingular: return "target singular";
    case EventCode::JointLimit: return "joint angle limit";
    case EventCode::VelocityLimit: return "joint velocity limit";
    case EventCode::TorqueLimit: return "torque limit";
    case EventCode::PositionStepLimit: return "position step limited";
    case EventCode::NonFiniteOutput: return "non-finite setpoint replaced";
    case EventCode::ActualStateInvalid: return "measured joint state has no valid pose";
    case EventCode::DriveFault: return "drive fault";
    case EventCode::HeartbeatLost: return "heartbeat lost";
    case EventCode::FeedbackLost: return "feedback lost";
    case EventCode::EnableTimeout: return "drive did not reach operation enabled";
    case EventCode::BootTimeout: return "bus did not become ready";
    case EventCode::StopComplete: return "controlled stop complete";
    case EventCode::StopFallback: return "stop path not feasible: quick stop";
    case EventCode::TrajectoryEnd: return "end of trajectory";
    case EventCode::BadPayload: return "payload value refused";
    case EventCode::BootFailed: return "a drive failed its boot";
  }
  return "unknown";
}

namespace {

/// Position and speed along a line decelerating from v0 >= 0 at rate a > 0.
void decel_1d(double v0, double a, double t, double& s, double& v, double& acc, bool& done) {
  const double T = v0 / a;
  if (t >= T) {
    s = 0.5 * v0 * T;
    v = 0.0;
    acc = 0.0;
    done = true;
  } else {
    s = v0 * t - 0.5 * a * t * t;
    v = v0 - a * t;
    acc = -a;
    done = false;
  }
}

}  // namespace

bool stop_sample(const model::CartesianSample& s0, const StopConfig& c, double t,
                 model::CartesianSample& out) {
  out = s0;
  out.t = s0.t + t;
  const double speed = s0.pd.norm();
  bool done_p = true, done_phi = true;
  if (speed > 0.0 && std::isfinite(speed)) {
    const Vec3 u = s0.pd / speed;
    double s = 0, v = 0, a = 0;
    decel_1d(speed, c.decel, t, s, v, a, done_p);
    out.p = s0.p + s * u;
    out.pd = v * u;
    out.pdd = a * u;
  } else {
    out.pd.setZero();
    out.pdd.setZero();
  }
  const double w = std::abs(s0.phid);
  if (w > 0.0 && std::isfinite(w)) {
    const double sg = s0.phid > 0.0 ? 1.0 : -1.0;
    double s = 0, v = 0, a = 0;
    decel_1d(w, c.phi_decel, t, s, v, a, done_phi);
    out.phi = s0.phi + sg * s;
    out.phid = sg * v;
    out.phidd = sg * a;
  } else {
    out.phid = 0.0;
    out.phidd = 0.0;
  }
  return done_p && done_phi;
}

GuardReport guard_setpoints(const JointLimits& L, double period, const Vec4& prev_position,
                            LawOutput& out) {
  GuardReport r;
  for (int j = 0; j < 4; ++j) {
    const auto bit = static_cast<std::uint8_t>(1u << j);
    const double lo = L.q_min[j], hi = L.q_max[j];
    double prev = prev_position[j];
    if (!std::isfinite(prev)) prev = 0.5 * (lo + hi);
    prev = std::clamp(prev, lo, hi);

    double& q = out.position[j];
    if (!std::isfinite(q)) {
      q = prev;
      r.non_finite |= bit;
    }
    for (double* v : {&out.velocity_offset[j], &out.torque_offset[j], &out.torque[j]}) {
      if (!std::isfinite(*v)) {
        *v = 0.0;
        r.non_finite |= bit;
      }
    }
    const double step = L.qd_max[j] * period;
    if (q > prev + step) {
      q = prev + step;
      r.step |= bit;
    } else if (q < prev - step) {
      q = prev - step;
      r.step |= bit;
    }
    if (q < lo || q > hi) {
      q = std::clamp(q, lo, hi);
      r.position |= bit;
    }
    const double vm = L.qd_max[j];
    if (std::abs(out.velocity_offset[j]) > vm) {
      out.velocity_offset[j] = std::clamp(out.velocity_offset[j], -vm, vm);
      r.velocity |= bit;
    }
    const double tm = L.tau_max[j];
    for (double* v : {&out.torque_offset[j], &out.torque[j]}) {
      if (std::abs(*v) > tm) {
        *v = std::clamp(*v, -tm, tm);
        r.torque |= bit;
      }
    }
  }
  return r;
}

}  // namespace delta::control
