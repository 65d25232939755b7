#include "delta/control/loop_source.hpp"

#include <algorithm>
#include <cmath>

#include "delta/control/ramp_in.hpp"

namespace delta::control {

namespace {

using model::CartesianSample;

CartesianSample home_at_rest(const CartesianSample& f0) {
  CartesianSample h;
  h.p = f0.p;
  h.phi = f0.phi;
  return h;  // derivatives zero
}

}  // namespace

Quintic1 quintic_to_rest(double x0, double v0, double a0, double x1, double T, double tau) noexcept {
  const double s = std::clamp(tau, 0.0, T);
  const double h = x1 - x0;
  const double T2 = T * T, T3 = T2 * T, T4 = T3 * T, T5 = T4 * T;
  const double c3 = (20.0 * h - 12.0 * v0 * T - 3.0 * a0 * T2) / (2.0 * T3);
  const double c4 = (-30.0 * h + 16.0 * v0 * T + 3.0 * a0 * T2) / (2.0 * T4);
  const double c5 = (12.0 * h - 6.0 * v0 * T - a0 * T2) / (2.0 * T5);
  Quintic1 q;
  q.x = x0 + s * (v0 + s * (0.5 * a0 + s * (c3 + s * (c4 + s * c5))));
  q.v = v0 + s * (a0 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)));
  q.a = a0 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5));
  return q;
}

std::vector<CartesianSample> test_trajectory_cycle(double period, const LoopShape& sh) {
  if (!(period > 0.0) || !(sh.ramp_in >= 0.0) || !(sh.t_end >= sh.ramp_in) || !(sh.ramp_out > 0.0) ||
      !(sh.dwell >= 0.0))
    return {};
  const auto n_traj = static_cast<std::size_t>(std::floor(sh.t_end / period + 1e-9)) + 1;
  const auto n_out = static_cast<std::size_t>(std::llround(sh.ramp_out / period));
  const auto n_dwell = static_cast<std::size_t>(std::llround(sh.dwell / period));
  if (n_out == 0) return {};
  const CartesianSample f0 = model::test_trajectory(0.0);
  const CartesianSample home = home_at_rest(f0);
  std::vector<CartesianSample> v;
  v.reserve(n_traj + n_out + n_dwell);

  // Ramp-in and stretch: p0 + w (f(t) - p0), derivatives by the product rule (ramp_in.hpp).
  for (std::size_t k = 0; k < n_traj; ++k) {
    const double t = static_cast<double>(k) * period;
    v.push_back(k == 0 ? home : ramp_in(model::test_trajectory(t), f0, t, sh.ramp_in));
  }

  // Ramp-out from the last stretch sample (its time is (n_traj - 1) period) to home at rest.
  const CartesianSample e = v.back();
  const double T = static_cast<double>(n_out) * period;
  for (std::size_t k = 1; k <= n_out; ++k) {
    const double tau = static_cast<double>(k) * period;
    if (k == n_out) {
      v.push_back(home);
      continue;
    }
    CartesianSample o;
    for (Eigen::Index i = 0; i < 3; ++i) {
      const Quintic1 q = quintic_to_rest(e.p[i], e.pd[i], e.pdd[i], home.p[i], T, tau);
      o.p[i] = q.x;
      o.pd[i] = q.v;
      o.pdd[i] = q.a;
    }
    const Quintic1 q = quintic_to_rest(e.phi, e.phid, e.phidd, home.phi, T, tau);
    o.phi = q.x;
    o.phid = q.v;
    o.phidd = q.a;
    v.push_back(o);
  }
  for (std::size_t k = 0; k < n_dwell; ++k) v.push_back(home);
  if (sh.dwell_first) std::rotate(v.begin(), v.end() - static_cast<std::ptrdiff_t>(n_dwell), v.end());
  for (std::size_t k = 0; k < v.size(); ++k) v[k].t = static_cast<double>(k) * period;
  return v;
}

bool LoopingPoseSource::sample(std::uint64_t j, PoseMessage& out) const noexcept {
  if (cycle_.empty()) return false;
  out.counter = static_cast<std::uint16_t>(j & 0xFFFFu);
  out.has_velocity = true;
  out.has_acceleration = true;
  out.sample = cycle_[static_cast<std::size_t>(j % cycle_.size())];
  return true;
}

}  // namespace delta::control
