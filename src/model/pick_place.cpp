#include "delta/model/pick_place.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace delta::model {
namespace {

/// s(u), s'(u), s''(u) of the rest-to-rest polynomial, u clamped to [0, 1].
struct Smooth {
  double s = 0.0, sd = 0.0, sdd = 0.0;
};

Smooth smooth7(double u) noexcept {
  if (u <= 0.0) return {};
  if (u >= 1.0) return {1.0, 0.0, 0.0};
  const double v = 1.0 - u, u2 = u * u;
  Smooth o;
  o.s = u2 * u2 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
  o.sd = 140.0 * u2 * u * v * v * v;
  o.sdd = 420.0 * u2 * v * v * (1.0 - 2.0 * u);
  return o;
}

/// A motion of amplitude a over [t0, t0 + T] at time t: value, velocity, acceleration.
Smooth motion(double a, double t0, double T, double t) noexcept {
  const Smooth m = smooth7((t - t0) / T);
  return {a * m.s, a * m.sd / T, a * m.sdd / (T * T)};
}

bool finite(double v) { return std::isfinite(v); }

}  // namespace

const char* validate(const PickPlaceShape& s) noexcept {
  if (!s.center.allFinite() || !finite(s.direction_deg)) return "center and direction must be finite";
  if (!(finite(s.width) && s.width >= 0.0) || !(finite(s.height) && s.height >= 0.0))
    return "width and height must be finite and >= 0";
  if (!(finite(s.lift_time) && s.lift_time > 0.0) || !(finite(s.across_time) && s.across_time > 0.0))
    return "lift_time and across_time must be finite and > 0";
  if (s.across_time < s.lift_time) return "across_time must be >= lift_time (the lift ends before the lowering starts)";
  if (!(finite(s.dwell) && s.dwell >= 0.0)) return "dwell must be finite and >= 0";
  return nullptr;
}

double pick_place_half_cycle(const PickPlaceShape& s) noexcept { return s.lift_time + s.across_time + s.dwell; }

CartesianSample pick_place(const PickPlaceShape& s, double t) noexcept {
  const double half = pick_place_half_cycle(s);
  const double cycle = 2.0 * half;
  double tc = t > 0.0 ? std::fmod(t, cycle) : 0.0;
  const bool back = tc >= half;
  if (back) tc -= half;
  const double th = 0.5 * s.lift_time;  // the across move starts half a lift in
  const Smooth up = motion(s.height, 0.0, s.lift_time, tc);
  const Smooth down = motion(s.height, s.across_time, s.lift_time, tc);  // ends at lift + across
  const Smooth across = motion(s.width, th, s.across_time, tc);
  const double a = s.direction_deg * std::numbers::pi / 180.0;
  const Vec3 e(std::cos(a), std::sin(a), 0.0);
  const Vec3 from = s.center + (back ? 0.5 : -0.5) * s.width * e;
  const double dir = back ? -1.0 : 1.0;
  CartesianSample o;
  o.t = t;
  o.p = from + dir * across.s * e + Vec3(0.0, 0.0, up.s - down.s);
  o.pd = dir * across.sd * e + Vec3(0.0, 0.0, up.sd - down.sd);
  o.pdd = dir * across.sdd * e + Vec3(0.0, 0.0, up.sdd - down.sdd);
  return o;
}

PathPeaks pick_place_peaks(const PickPlaceShape& s) noexcept {
  PathPeaks pk;
  const double half = pick_place_half_cycle(s);
  constexpr int kSteps = 20000;
  for (int i = 0; i <= kSteps; ++i) {
    const CartesianSample x = pick_place(s, half * i / kSteps);
    pk.speed = std::max(pk.speed, x.pd.norm());
    pk.acceleration = std::max(pk.acceleration, x.pdd.norm());
  }
  return pk;
}

}  // namespace delta::model
