#include "delta/model/estimator.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace delta::model {
namespace {

constexpr int kMaxCoef = kMaxEstimatorOrder + 1;
using VMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxEstimatorWindow, kMaxCoef>;
using GMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCoef, kMaxCoef>;
using AMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCoef, kMaxEstimatorWindow>;

}  // namespace

bool poly_fit_weights(const double* tau, int n, int order, PolyWeights& out) {
  if (order < 2 || order > kMaxEstimatorOrder || n <= order || n > kMaxEstimatorWindow)
    return false;
  // Scale the abscissas to [-1, 1] so the normal equations stay well conditioned.
  double scale = 0.0;
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(tau[k])) return false;
    scale = std::max(scale, std::fabs(tau[k]));
  }
  if (!(scale > 0.0)) return false;
  const int m = order + 1;
  VMat V(n, m);
  for (int k = 0; k < n; ++k) {
    const double s = tau[k] / scale;
    double pw = 1.0;
    for (int j = 0; j < m; ++j) {
      V(k, j) = pw;
      pw *= s;
    }
  }
  const GMat G = V.transpose() * V;
  Eigen::LDLT<GMat> ldlt(G);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const AMat A = ldlt.solve(V.transpose());  // coefficient j = row j . y
  if (!A.allFinite()) return false;
  // Guard against (nearly) coincident abscissas: the fit must reproduce 1, s, s^2.
  for (int j = 0; j < 3; ++j) {
    for (int r = 0; r < 3; ++r) {
      double acc = 0.0;
      for (int k = 0; k < n; ++k) acc += A(r, k) * V(k, j);
      if (std::fabs(acc - (r == j ? 1.0 : 0.0)) > 1e-8) return false;
    }
  }
  out = PolyWeights{};
  out.n = n;
  for (int k = 0; k < n; ++k) {
    out.w0[k] = A(0, k);
    out.w1[k] = A(1, k) / scale;
    out.w2[k] = 2.0 * A(2, k) / (scale * scale);
  }
  return true;
}

bool DerivativeEstimator::configure(const EstimatorConfig& cfg) {
  configured_ = false;
  if (!(cfg.period > 0.0) || !std::isfinite(cfg.period)) return false;
  if (cfg.window > kMaxEstimatorWindow || cfg.window <= cfg.order) return false;
  if (cfg.delay < 0 || cfg.delay >= cfg.window) return false;
  // Abscissas in samples: oldest k = 0 ... newest k = N-1; evaluation at N-1-delay.
  std::array<double, kMaxEstimatorWindow> tau{};
  for (int k = 0; k < cfg.window; ++k) tau[k] = static_cast<double>(k - (cfg.window - 1 - cfg.delay));
  PolyWeights w;
  if (!poly_fit_weights(tau.data(), cfg.window, cfg.order, w)) return false;
  for (int k = 0; k < cfg.window; ++k) {
    w1_[k] = w.w1[k] / cfg.period;
    w2_[k] = w.w2[k] / (cfg.period * cfg.period);
  }
  cfg_ = cfg;
  configured_ = true;
  reset();
  return true;
}

void DerivativeEstimator::reset() {
  head_ = 0;
  count_ = 0;
}

EstimatorCode DerivativeEstimator::push(double t, const Vec3& p, double phi, CartesianSample& out) {
  if (!configured_) return EstimatorCode::NotConfigured;
  if (!std::isfinite(t) || !p.allFinite() || !std::isfinite(phi)) return EstimatorCode::NonFinite;
  const int n = cfg_.window;
  buf_[head_] = Vec4(p.x(), p.y(), p.z(), phi);
  tbuf_[head_] = t;
  head_ = head_ + 1 == n ? 0 : head_ + 1;
  if (count_ < n) ++count_;
  if (count_ < n) return EstimatorCode::Filling;
  // head_ now indexes the oldest sample (k = 0).
  const int ie = (head_ + n - 1 - cfg_.delay) % n;  // the evaluation sample
  const Vec4 ref = buf_[ie];
  Vec4 d1 = Vec4::Zero(), d2 = Vec4::Zero();
  int idx = head_;
  for (int k = 0; k < n; ++k) {
    const Vec4 y = buf_[idx] - ref;  // weights of derivatives sum to 0: subtract for precision
    d1 += w1_[k] * y;
    d2 += w2_[k] * y;
    idx = idx + 1 == n ? 0 : idx + 1;
  }
  out.t = tbuf_[ie];
  out.p = ref.head<3>();
  out.phi = ref[3];
  out.pd = d1.head<3>();
  out.phid = d1[3];
  out.pdd = d2.head<3>();
  out.phidd = d2[3];
  return EstimatorCode::Ok;
}

bool estimate_derivatives_centred(std::span<CartesianSample> s, int window, int order) {
  const int total = static_cast<int>(s.size());
  const int n = std::min(window, total);
  if (order < 2 || order > kMaxEstimatorOrder || n <= order || window > kMaxEstimatorWindow)
    return false;
  std::array<double, kMaxEstimatorWindow> tau{};
  PolyWeights w;
  for (int i = 0; i < total; ++i) {
    int first = i - (n - 1) / 2;
    first = std::clamp(first, 0, total - n);
    for (int k = 0; k < n; ++k) tau[k] = s[first + k].t - s[i].t;
    if (!poly_fit_weights(tau.data(), n, order, w)) return false;
    Vec4 d1 = Vec4::Zero(), d2 = Vec4::Zero();
    const Vec4 ref(s[i].p.x(), s[i].p.y(), s[i].p.z(), s[i].phi);
    for (int k = 0; k < n; ++k) {
      const CartesianSample& q = s[first + k];
      const Vec4 y = Vec4(q.p.x(), q.p.y(), q.p.z(), q.phi) - ref;
      d1 += w.w1[k] * y;
      d2 += w.w2[k] * y;
    }
    // Only pd/pdd are written; p and t, which the later fits read, stay unchanged.
    s[i].pd = d1.head<3>();
    s[i].phid = d1[3];
    s[i].pdd = d2.head<3>();
    s[i].phidd = d2[3];
  }
  return true;
}

}  // namespace delta::model
