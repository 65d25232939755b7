#pragma once
// Shared helpers of the model tests: finite-difference stencils, a workspace grid, a
// second (random, smooth) trajectory and a per-chain reachability test written from
// geometry alone (not from the library's closed form).
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <type_traits>
#include <vector>

#include "delta/model/kinematics.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::model::testing {

inline bool finite(const Vec3& v) { return v.allFinite(); }

/// Five-point central first derivative, error h^4/30 f^(5) [+ roundoff ~ eps f / h].
template <class F>
auto d1_5pt(const F& f, double x, double h) {
  using R = std::decay_t<decltype(f(x))>;  // evaluated (no Eigen expression of temporaries)
  const R a = f(x - 2 * h), b = f(x - h), c = f(x + h), d = f(x + 2 * h);
  const R r = (a - 8.0 * b + 8.0 * c - d) / (12.0 * h);
  return r;
}

/// Five-point central second derivative, error h^4/90 f^(6) [+ roundoff ~ eps f / h^2].
template <class F>
auto d2_5pt(const F& f, double x, double h) {
  using R = std::decay_t<decltype(f(x))>;
  const R a = f(x - 2 * h), b = f(x - h), c = f(x), d = f(x + h), e = f(x + 2 * h);
  const R r = (-a + 16.0 * b - 30.0 * c + 16.0 * d - e) / (12.0 * h * h);
  return r;
}

/// The workspace grid of the tests: x, y in [-0.60, 0.60] m, z in [-1.30, -0.20] m, step
/// 0.02 m (61 x 61 x 56 = 208 376 points). Only part of it is reachable.
inline std::vector<Vec3> workspace_grid() {
  std::vector<Vec3> g;
  for (int k = 0; k <= 55; ++k)
    for (int j = 0; j <= 60; ++j)
      for (int i = 0; i <= 60; ++i)
        g.emplace_back(-0.60 + 0.02 * i, -0.60 + 0.02 * j, -1.30 + 0.02 * k);
  return g;
}

/// Whether chain i can reach the platform point p at all, from the geometry: the
/// distance from the shifted platform point c = p - r_b u_i to the crank-tip circle
/// (radius l_a about A_i in the crank plane) spans [sqrt((rho-l_a)^2+Y^2), sqrt((rho+l_a)^2+Y^2)]
/// with rho the in-plane distance of c from A_i and Y its offset along the drive axis.
/// Distance range [dmin, dmax] from chain i's shifted platform point to its crank circle [m].
inline std::array<double, 2> chain_distance_range(const Params& P, const Vec3& p, int i) {
  const double c = P.cos_theta[i], s = P.sin_theta[i];
  const double la = P.raw.geometry.l_a;
  const double X = p.x() * c + p.y() * s - P.raw.geometry.r_a + P.raw.geometry.r_b;
  const double Y = -p.x() * s + p.y() * c;
  const double rho = std::hypot(X, p.z());
  return {std::hypot(rho - la, Y), std::hypot(rho + la, Y)};
}

inline bool chain_reachable(const Params& P, const Vec3& p, int i) {
  const auto d = chain_distance_range(P, p, i);
  const double lb = P.raw.geometry.l_b;
  return d[0] <= lb && lb <= d[1];
}

/// A second test trajectory: a sum of three sinusoids per axis with random amplitudes,
/// frequencies (0.3 .. 4 Hz) and phases about (0, 0, -0.80) m, exact derivatives.
class RandomSmoothTrajectory {
 public:
  explicit RandomSmoothTrajectory(unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> amp(0.02, 0.07), freq(0.3, 4.0), ph(0.0, 6.283185307179586);
    for (int a = 0; a < 3; ++a) {
      for (int k = 0; k < 3; ++k) {
        amp_[a][k] = (a == 2 ? 0.5 : 1.0) * amp(rng);
        w_[a][k] = 6.283185307179586 * freq(rng);
        ph_[a][k] = ph(rng);
      }
    }
  }
  CartesianSample operator()(double t) const {
    CartesianSample s;
    s.t = t;
    s.p = centre_;
    for (int a = 0; a < 3; ++a) {
      for (int k = 0; k < 3; ++k) {
        const double arg = w_[a][k] * t + ph_[a][k];
        s.p[a] += amp_[a][k] * std::sin(arg);
        s.pd[a] += amp_[a][k] * w_[a][k] * std::cos(arg);
        s.pdd[a] += -amp_[a][k] * w_[a][k] * w_[a][k] * std::sin(arg);
      }
    }
    return s;
  }

 private:
  Vec3 centre_{0.0, 0.0, -0.80};
  double amp_[3][3]{}, w_[3][3]{}, ph_[3][3]{};
};

}  // namespace delta::model::testing
