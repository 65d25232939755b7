#pragma once
// The ramp-in blend: a trajectory f(t) entered from rest at its start pose p0 = f(0),
//   p(t) = p0 + w(t / ramp) (f(t) - p0),   w(u) = 10 u^3 - 15 u^4 + 6 u^5 for 0 <= u < 1,
//                                           w = 1 from t = ramp on,
// phi likewise, with the exact first and second time derivatives by the product rule:
//   p'  = w' d + w f',   p'' = w'' d + 2 w' f' + w f'',   d = f(t) - p0.
// w, w' and w'' are zero at u = 0 and w = 1, w' = w'' = 0 at u = 1, so the motion starts at
// rest at p0 and is exactly f(t) from t = ramp on. Used by the looping pose source of the
// soak (loop_source.hpp) and by the closed-loop bench's trajectories (tools/closedloop).
//
// Units: t and ramp [s]; poses SI (m, rad and their derivatives). Pure, no allocation.
#include "delta/model/trajectory.hpp"

namespace delta::control {

/// The blend weight w(t / ramp) and its time derivatives w' [1/s], w'' [1/s^2].
/// ramp <= 0 or t >= ramp: w = 1, w' = w'' = 0 (no blend).
struct RampBlend {
  double w = 1.0, wd = 0.0, wdd = 0.0;
};

inline RampBlend ramp_blend(double t, double ramp) noexcept {
  if (ramp <= 0.0 || t >= ramp) return {};
  const double u = t / ramp;
  RampBlend b;
  b.w = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
  b.wd = 30.0 * u * u * (1.0 - u) * (1.0 - u) / ramp;
  b.wdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (ramp * ramp);
  return b;
}

/// The blended sample at time t: p0 + w (f - p0) with the product-rule derivatives, where
/// f = f(t) and f0 = f(0) (only f0's p and phi are used). The result's t is t.
inline model::CartesianSample ramp_in(const model::CartesianSample& f, const model::CartesianSample& f0, double t,
                                      double ramp) noexcept {
  const RampBlend b = ramp_blend(t, ramp);
  model::CartesianSample o;
  o.t = t;
  const model::Vec3 d = f.p - f0.p;
  o.p = f0.p + b.w * d;
  o.pd = b.wd * d + b.w * f.pd;
  o.pdd = b.wdd * d + 2.0 * b.wd * f.pd + b.w * f.pdd;
  const double dphi = f.phi - f0.phi;
  o.phi = f0.phi + b.w * dphi;
  o.phid = b.wd * dphi + b.w * f.phid;
  o.phidd = b.wdd * dphi + 2.0 * b.wd * f.phid + b.w * f.phidd;
  return o;
}

}  // namespace delta::control
