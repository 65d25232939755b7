#pragma once
// The CSP interpolator of the simulated drive: how the position demand runs between two
// SYNC points. Pure functions, no state, no allocation.
//
// Units: whatever the caller uses consistently (the drive: counts, counts/s, s).
//
// Cubic (Hermite) interpolation between two knots (p0, v0) at s = 0 and (p1, v1) at s = T:
//   u = s / T,
//   p(s) = h00(u) p0 + h10(u) T v0 + h01(u) p1 + h11(u) T v1
//   h00 = 2u^3 - 3u^2 + 1,  h10 = u^3 - 2u^2 + u,  h01 = -2u^3 + 3u^2,  h11 = u^3 - u^2
// with its first and second derivatives with respect to s. It meets both knots with both
// slopes (C1 across SYNC points when each interval starts where the last one ended), and
// it reproduces any cubic polynomial p(s) exactly when given p and p' at the knots; the
// error for a smooth path is at most T^4 max|p''''| / 384.
// For s outside [0, T] the cubic is evaluated at the clamped s (the demand stays at the
// last knot, with its slope; the drive then waits for the next SYNC).

namespace delta::sim::drives {

struct CspDemand {
  double position = 0.0;      ///< demand position
  double velocity = 0.0;      ///< its time derivative
  double acceleration = 0.0;  ///< its second time derivative
};

/// Hermite cubic through (p0, v0) at s = 0 and (p1, v1) at s = T (T > 0), at s in [0, T].
constexpr CspDemand hermite(double p0, double v0, double p1, double v1, double T, double s) noexcept {
  if (!(T > 0.0)) return CspDemand{p1, v1, 0.0};
  const double sc = s < 0.0 ? 0.0 : (s > T ? T : s);
  const double u = sc / T;
  const double u2 = u * u;
  const double u3 = u2 * u;
  const double d = p1 - p0;
  CspDemand o;
  o.position = (2.0 * u3 - 3.0 * u2 + 1.0) * p0 + (u3 - 2.0 * u2 + u) * T * v0 + (-2.0 * u3 + 3.0 * u2) * p1 +
               (u3 - u2) * T * v1;
  // d/ds = (1/T) d/du
  o.velocity = (6.0 * u - 6.0 * u2) * d / T + (3.0 * u2 - 4.0 * u + 1.0) * v0 + (3.0 * u2 - 2.0 * u) * v1;
  o.acceleration = ((6.0 - 12.0 * u) * d / T + (6.0 * u - 4.0) * v0 + (6.0 * u - 2.0) * v1) / T;
  return o;
}

/// Straight line from p0 at s = 0 to p1 at s = T (T > 0), s clamped to [0, T].
constexpr CspDemand linear(double p0, double p1, double T, double s) noexcept {
  if (!(T > 0.0)) return CspDemand{p1, 0.0, 0.0};
  const double sc = s < 0.0 ? 0.0 : (s > T ? T : s);
  return CspDemand{p0 + (p1 - p0) * (sc / T), (p1 - p0) / T, 0.0};
}

}  // namespace delta::sim::drives
