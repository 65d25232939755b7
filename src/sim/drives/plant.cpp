#include "delta/sim/drives/plant.hpp"

#include <algorithm>
#include <cmath>

namespace delta::sim::drives {

InertiaPlant::InertiaPlant(const InertiaAxis* axes, std::size_t n) noexcept
    : n_(std::min(n, kMaxAxes)) {
  for (std::size_t i = 0; i < n_; ++i) {
    par_[i] = axes[i];
    if (!(par_[i].inertia > 0.0)) par_[i].inertia = 1e-6;
    if (!(par_[i].viscous >= 0.0)) par_[i].viscous = 0.0;
    x_[i] = JointState{par_[i].q0, par_[i].qd0};
  }
}

void InertiaPlant::step(double dt, const double* joint_torque_Nm) noexcept {
  if (!(dt > 0.0)) return;
  for (std::size_t i = 0; i < n_; ++i) {
    const InertiaAxis& p = par_[i];
    JointState& s = x_[i];
    tau_[i] = joint_torque_Nm[i];
    if (braked_[i]) {
      s.qd = 0.0;
      continue;
    }
    const double u = joint_torque_Nm[i] + p.gravity_torque * std::cos(s.q);  // [N m]
    if (p.viscous > 0.0) {
      // qd(t) = u/b + (qd0 - u/b) e^{-a t}, a = b/J
      // q(t)  = q0 + (u/b) t + (qd0 - u/b) (1 - e^{-a t}) / a
      const double a = p.viscous / p.inertia;
      const double v_inf = u / p.viscous;
      const double em1 = std::expm1(-a * dt);  // e^{-a dt} - 1, accurate for small a dt
      const double dv = s.qd - v_inf;
      s.q += v_inf * dt - dv * em1 / a;
      s.qd = v_inf + dv * (1.0 + em1);
    } else {
      const double acc = u / p.inertia;
      s.q += s.qd * dt + 0.5 * acc * dt * dt;
      s.qd += acc * dt;
    }
  }
}

bool InertiaPlant::set_brake(std::size_t axis, bool engaged) noexcept {
  if (axis >= n_) return false;
  braked_[axis] = engaged;
  if (engaged) x_[axis].qd = 0.0;
  return true;
}

JointState InertiaPlant::joint(std::size_t axis) const noexcept {
  return axis < n_ ? x_[axis] : JointState{};
}

void InertiaPlant::set_state(std::size_t axis, JointState s) noexcept {
  if (axis < n_) x_[axis] = s;
}

double InertiaPlant::applied_torque(std::size_t axis) const noexcept {
  return axis < n_ ? tau_[axis] : 0.0;
}

}  // namespace delta::sim::drives
