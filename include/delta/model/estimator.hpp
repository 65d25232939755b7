#pragma once
// Numerical derivatives of a pose stream (the report's §1 allows them when the
// interpolator sends poses only): a sliding least-squares polynomial fit
// (Savitzky-Golay) over a fixed window of the last N samples.
//
// Causal estimator (the real-time loop): every cycle push the newest pose; the output
// is the pose, velocity and acceleration at the sample `delay` periods back, i.e. at
// t_out = t_newest - delay * period. All three refer to that same instant, so a
// controller that runs on the output follows the trajectory exactly, only shifted in
// time by the stated, constant delay. delay = (N-1)/2 (centre of the window) gives the
// smallest error and the best noise rejection; delay = 0 extrapolates to the newest
// sample (no delay, much larger error — see BENCHMARKS.md "Estimator").
//
// Properties: exact for polynomials up to `order` (any delay); fixed-size storage, no
// heap, no exceptions, O(4 N) multiply-adds per push; assumes a constant sample period.
// The reported position is the raw sample at t_out (not smoothed). Quantisation noise
// of amplitude q is amplified by sum|w1| q / h and sum|w2| q / h^2, which the LS fit
// keeps small compared to finite differences over adjacent samples.
#include <array>
#include <span>

#include "delta/model/kinematics.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::model {

inline constexpr int kMaxEstimatorWindow = 33;
inline constexpr int kMaxEstimatorOrder = 4;

/// Least-squares weights for value, first and second derivative at one evaluation point:
/// y(t_e) ~ sum_k w0[k] y_k, y'(t_e) ~ sum_k w1[k] y_k, y''(t_e) ~ sum_k w2[k] y_k.
struct PolyWeights {
  int n = 0;
  std::array<double, kMaxEstimatorWindow> w0{}, w1{}, w2{};
};

/// Weights of the degree-`order` least-squares polynomial through the points
/// tau[0..n-1] (abscissas relative to the evaluation point, in s). Requires
/// 2 <= order <= kMaxEstimatorOrder, order < n <= kMaxEstimatorWindow and distinct tau.
/// Returns false if not met.
bool poly_fit_weights(const double* tau, int n, int order, PolyWeights& out);

struct EstimatorConfig {
  int window = 9;         ///< N, samples in the fit (order < N <= kMaxEstimatorWindow)
  int order = 3;          ///< polynomial degree, 2..kMaxEstimatorOrder
  int delay = 4;          ///< samples back from the newest (0..N-1); (N-1)/2 = centred
  double period = 1e-3;   ///< sample period h [s], > 0
};

enum class EstimatorCode : unsigned char {
  Ok = 0,
  Filling,    ///< fewer than N samples since reset: output not valid yet
  NonFinite,  ///< the pushed pose was NaN/inf; it was not stored
  NotConfigured,
};

/// Causal sliding-window derivative estimator for (x, y, z, phi).
class DerivativeEstimator {
 public:
  /// Computes the weights; returns false (and stays unconfigured) on a bad config.
  bool configure(const EstimatorConfig& cfg);
  /// Forgets all samples (e.g. after a stop); the configuration is kept.
  void reset();
  /// Pushes the pose sampled at time t (one period after the previous one) and, once N
  /// samples are in, writes the estimate for t - delay * period into `out`.
  EstimatorCode push(double t, const Vec3& p, double phi, CartesianSample& out);

  const EstimatorConfig& config() const { return cfg_; }
  /// Output delay [s] = delay * period.
  double delay_seconds() const { return cfg_.delay * cfg_.period; }
  bool configured() const { return configured_; }

 private:
  EstimatorConfig cfg_{};
  bool configured_ = false;
  std::array<double, kMaxEstimatorWindow> w1_{}, w2_{};  // scaled by 1/h, 1/h^2
  std::array<Vec4, kMaxEstimatorWindow> buf_{};          // ring of (x, y, z, phi)
  std::array<double, kMaxEstimatorWindow> tbuf_{};
  int head_ = 0;   // index of the next write
  int count_ = 0;  // samples stored, saturates at N
};

/// Offline (non-causal) estimate for a whole recorded trajectory: at each sample, a
/// degree-`order` LS fit over the `window` samples centred on it (shifted inward at
/// both ends), on the actual time stamps (non-uniform spacing allowed). Fills pd, pdd,
/// phid, phidd; p, phi, t are kept. No delay. Returns false if the arguments do not
/// allow a fit (fewer samples than order + 1, bad window).
bool estimate_derivatives_centred(std::span<CartesianSample> samples, int window, int order);

}  // namespace delta::model
