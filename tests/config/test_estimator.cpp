// The sliding least-squares derivative estimator: exact on polynomials up to its
// order, output delay as stated, no heap in push(), offline centred variant.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>

#include "delta/model/estimator.hpp"

// Counts global allocations so a test can show push() does none.
namespace {
std::atomic<long> g_allocs{0};
}
void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace delta::model;

namespace {

// A polynomial of degree `deg` per channel, with its derivatives.
struct Poly {
  int deg;
  double c[4][6];
  double val(int ch, double t, int der) const {
    double acc = 0.0;
    for (int j = der; j <= deg; ++j) {
      double f = 1.0;
      for (int k = 0; k < der; ++k) f *= j - k;
      acc += c[ch][j] * f * std::pow(t, j - der);
    }
    return acc;
  }
};

Poly make_poly(int deg) {
  Poly p{deg, {}};
  for (int ch = 0; ch < 4; ++ch)
    for (int j = 0; j <= deg; ++j) p.c[ch][j] = 0.3 * (ch + 1) * std::pow(-1.0, j) / (j + 1.0) + 0.01 * j;
  return p;
}

}  // namespace

TEST(Estimator, ExactOnPolynomialsUpToOrder) {
  for (int order = 2; order <= kMaxEstimatorOrder; ++order) {
    for (int window : {order + 1, 7, 9, 15}) {
      if (window <= order) continue;
      for (int delay : {0, (window - 1) / 2, window - 1}) {
        for (int deg = 0; deg <= order; ++deg) {
          const Poly P = make_poly(deg);
          DerivativeEstimator est;
          const double h = 2.5e-4;
          ASSERT_TRUE(est.configure({window, order, delay, h}));
          CartesianSample out;
          const double t0 = 0.37;
          for (int k = 0; k < window + 5; ++k) {
            const double t = t0 + k * h;
            const auto code =
                est.push(t, Vec3(P.val(0, t, 0), P.val(1, t, 0), P.val(2, t, 0)), P.val(3, t, 0), out);
            ASSERT_EQ(code, k + 1 < window ? EstimatorCode::Filling : EstimatorCode::Ok);
            if (code != EstimatorCode::Ok) continue;
            const double te = t - delay * h;
            ASSERT_NEAR(out.t, te, 1e-15);
            for (int ch = 0; ch < 3; ++ch) {
              EXPECT_NEAR(out.p[ch], P.val(ch, te, 0), 1e-15);
              // relative to the derivative's natural scale; round-off grows ~ 1/h, 1/h^2
              EXPECT_NEAR(out.pd[ch], P.val(ch, te, 1), 1e-9)
                  << "order " << order << " window " << window << " delay " << delay << " deg " << deg;
              EXPECT_NEAR(out.pdd[ch], P.val(ch, te, 2), 5e-5)
                  << "order " << order << " window " << window << " delay " << delay << " deg " << deg;
            }
            EXPECT_NEAR(out.phid, P.val(3, te, 1), 1e-9);
            EXPECT_NEAR(out.phidd, P.val(3, te, 2), 5e-5);
          }
        }
      }
    }
  }
}

TEST(Estimator, NotExactAboveOrder) {
  // a cubic through an order-2 fit evaluated at the newest sample: biased, so the test
  // above can fail.
  DerivativeEstimator est;
  ASSERT_TRUE(est.configure({7, 2, 0, 1e-3}));
  CartesianSample out;
  for (int k = 0; k < 7; ++k) {
    const double t = k * 1e-3;
    est.push(t, Vec3(t * t * t * 1e6, 0, 0), 0.0, out);
  }
  const double t = 6e-3;
  EXPECT_GT(std::fabs(out.pdd.x() - 6.0 * t * 1e6), 1.0);
}

TEST(Estimator, DelayAsStatedOnSine) {
  // A 5 Hz sine at 1 kHz: the output must match the signal at t - delay*h, not at t.
  const double h = 1e-3, w = 2.0 * M_PI * 5.0;
  DerivativeEstimator est;
  ASSERT_TRUE(est.configure({9, 4, 4, h}));
  EXPECT_DOUBLE_EQ(est.delay_seconds(), 4e-3);
  CartesianSample out;
  double worst_at_te = 0.0, worst_at_t = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double t = k * h;
    if (est.push(t, Vec3(std::sin(w * t), 0, 0), 0.0, out) != EstimatorCode::Ok) continue;
    const double te = t - 4 * h;
    EXPECT_DOUBLE_EQ(out.t, te);
    worst_at_te = std::max(worst_at_te, std::fabs(out.pd.x() - w * std::cos(w * te)));
    worst_at_t = std::max(worst_at_t, std::fabs(out.pd.x() - w * std::cos(w * t)));
  }
  EXPECT_LT(worst_at_te, 1e-4 * w);  // fit error is O((w h)^4)
  EXPECT_GT(worst_at_t, 0.1 * w);    // a 4 ms shift of a 5 Hz sine is ~0.126 w
}

TEST(Estimator, BadConfigRefused) {
  DerivativeEstimator est;
  CartesianSample out;
  EXPECT_EQ(est.push(0, Vec3::Zero(), 0, out), EstimatorCode::NotConfigured);
  EXPECT_FALSE(est.configure({3, 3, 1, 1e-3}));   // window must exceed order
  EXPECT_FALSE(est.configure({9, 1, 4, 1e-3}));   // order >= 2 for accelerations
  EXPECT_FALSE(est.configure({9, 5, 4, 1e-3}));   // order too high
  EXPECT_FALSE(est.configure({9, 3, 9, 1e-3}));   // delay outside the window
  EXPECT_FALSE(est.configure({9, 3, -1, 1e-3}));
  EXPECT_FALSE(est.configure({9, 3, 4, 0.0}));
  EXPECT_FALSE(est.configure({kMaxEstimatorWindow + 1, 3, 4, 1e-3}));
  EXPECT_FALSE(est.configured());
  ASSERT_TRUE(est.configure({9, 3, 4, 1e-3}));
  EXPECT_EQ(est.push(0, Vec3(NAN, 0, 0), 0, out), EstimatorCode::NonFinite);
  EXPECT_EQ(est.push(0, Vec3::Zero(), 0, out), EstimatorCode::Filling);
  est.reset();
  for (int k = 0; k < 8; ++k) EXPECT_EQ(est.push(k, Vec3::Zero(), 0, out), EstimatorCode::Filling);
  EXPECT_EQ(est.push(8, Vec3::Zero(), 0, out), EstimatorCode::Ok);
}

TEST(Estimator, PushDoesNotAllocate) {
  DerivativeEstimator est;
  ASSERT_TRUE(est.configure({kMaxEstimatorWindow, 4, 16, 1e-3}));
  CartesianSample out;
  const long before = g_allocs.load();
  double sink = 0.0;
  for (int k = 0; k < 1000; ++k) {
    est.push(k * 1e-3, Vec3(std::sin(k * 1e-2), 0.1, -0.7), 0.0, out);
    sink += out.pdd.x();
  }
  EXPECT_EQ(g_allocs.load(), before);
  // configure() does not allocate either (fixed-capacity Eigen matrices)
  const long before2 = g_allocs.load();
  ASSERT_TRUE(est.configure({15, 3, 7, 2.5e-4}));
  EXPECT_EQ(g_allocs.load(), before2);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(Estimator, QuantisationNoiseBounded) {
  // Constant velocity quantised to 1 nm at 4 kHz: the velocity error stays within the
  // bound sum|w1| * q/2 that the weights imply (checked against that bound).
  const double h = 2.5e-4, q = 1e-9, v = 0.3;
  PolyWeights w;
  std::vector<double> tau(9);
  for (int k = 0; k < 9; ++k) tau[k] = (k - 4) * h;
  ASSERT_TRUE(poly_fit_weights(tau.data(), 9, 3, w));
  double l1 = 0.0, l2 = 0.0;
  for (int k = 0; k < 9; ++k) {
    l1 += std::fabs(w.w1[k]);
    l2 += std::fabs(w.w2[k]);
  }
  DerivativeEstimator est;
  ASSERT_TRUE(est.configure({9, 3, 4, h}));
  CartesianSample out;
  double e1 = 0.0, e2 = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double t = k * h;
    const double x = std::round((0.1 + v * t) / q) * q;
    if (est.push(t, Vec3(x, 0, 0), 0.0, out) != EstimatorCode::Ok) continue;
    e1 = std::max(e1, std::fabs(out.pd.x() - v));
    e2 = std::max(e2, std::fabs(out.pdd.x()));
  }
  EXPECT_LE(e1, l1 * q / 2 * (1 + 1e-6));
  EXPECT_LE(e2, l2 * q / 2 * (1 + 1e-6));
  EXPECT_GT(e1, 0.0);  // the quantisation is really there
}

TEST(Estimator, CentredOfflineExactAndNonUniform) {
  const Poly P = make_poly(3);
  std::vector<CartesianSample> s(40);
  double t = 0.0;
  for (int i = 0; i < 40; ++i) {
    t += 1e-3 * (1.0 + 0.3 * std::sin(i));  // non-uniform spacing
    s[i].t = t;
    s[i].p = Vec3(P.val(0, t, 0), P.val(1, t, 0), P.val(2, t, 0));
    s[i].phi = P.val(3, t, 0);
  }
  ASSERT_TRUE(estimate_derivatives_centred(s, 7, 3));
  for (int i = 0; i < 40; ++i) {  // including both ends (shifted windows)
    EXPECT_NEAR(s[i].pd.y(), P.val(1, s[i].t, 1), 1e-8) << i;
    EXPECT_NEAR(s[i].pdd.z(), P.val(2, s[i].t, 2), 1e-4) << i;
    EXPECT_NEAR(s[i].phidd, P.val(3, s[i].t, 2), 1e-4) << i;
  }
  std::vector<CartesianSample> few(3);
  EXPECT_FALSE(estimate_derivatives_centred(few, 7, 3));  // too few samples for a cubic
}
