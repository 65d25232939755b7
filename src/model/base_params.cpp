#include "delta/model/base_params.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

namespace delta::model {
namespace {

/// The stacked regressor over `states` random reachable states (4 rows each).
Eigen::MatrixXd stacked(const Params& P, Reduction red, int states, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd W(4 * states, kParamCount);
  int n = 0;
  for (int tries = 0; n < states && tries < 100 * states; ++tries) {
    const Vec3 p(0.25 * u(rng), 0.25 * u(rng), -0.78 + 0.12 * u(rng));
    const Vec3 pd(3.0 * u(rng), 3.0 * u(rng), 3.0 * u(rng));
    const Vec3 pdd(100.0 * u(rng), 100.0 * u(rng), 100.0 * u(rng));
    const double phid = 20.0 * u(rng), phidd = 500.0 * u(rng);
    KinData kd;
    if (!inverse_kinematics(P, p, kd).ok() || !differential_kinematics(P, pd, pdd, kd).ok()) continue;
    Regressor Y;
    if (!regressor(P, red, kd, phid, phidd, Y).ok()) continue;
    W.middleRows<4>(4 * n) = Y;
    ++n;
  }
  W.conservativeResize(4 * n, kParamCount);
  return W;
}

}  // namespace

const std::vector<int>& base_preference() {
  static const std::vector<int> order = {
      kParMP,          kParMBC,         kParMT,          kParThetaT,      kParThetaTphi,   kParThetaAB,
      kParMABlAB,      kParViscous + 0, kParViscous + 1, kParViscous + 2, kParViscous + 3, kParCoulomb + 0,
      kParCoulomb + 1, kParCoulomb + 2, kParCoulomb + 3, kParThetaBC};
  return order;
}

BaseParameters base_parameters(const Params& P, Reduction red, int states, unsigned seed) {
  BaseParameters b;
  b.reduction = red;
  const Eigen::MatrixXd W = stacked(P, red, states, seed);
  Eigen::VectorXd norm(kParamCount);
  for (int k = 0; k < kParamCount; ++k) norm[k] = W.col(k).norm();
  const double big = norm.maxCoeff();
  // Greedy selection in the order of preference on the normalised columns: keep a column
  // when what is left of it after projection on the kept ones is not rounding.
  constexpr double kTol = 1e-8;
  Eigen::MatrixXd Q(W.rows(), 0);
  for (const int k : base_preference()) {
    if (!(norm[k] > 1e-14 * big)) {
      b.absent.push_back(k);
      continue;
    }
    Eigen::VectorXd c = W.col(k) / norm[k];
    for (int pass = 0; pass < 2; ++pass) c -= Q * (Q.transpose() * c);  // twice: re-orthogonalise
    if (c.norm() > kTol) {
      Q.conservativeResize(Eigen::NoChange, Q.cols() + 1);
      Q.col(Q.cols() - 1) = c / c.norm();
      b.kept.push_back(k);
    } else {
      b.regrouped.push_back(k);
    }
  }
  b.count = static_cast<int>(b.kept.size());
  // Regrouped columns as combinations of the kept ones (unnormalised, SI units).
  Eigen::MatrixXd Wk(W.rows(), b.count);
  for (int i = 0; i < b.count; ++i) Wk.col(i) = W.col(b.kept[static_cast<std::size_t>(i)]);
  b.K = Eigen::MatrixXd::Zero(b.count, kParamCount);
  for (int i = 0; i < b.count; ++i) b.K(i, b.kept[static_cast<std::size_t>(i)]) = 1.0;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Wk);
  for (const int d : b.regrouped) b.K.col(d) = qr.solve(W.col(d));
  Eigen::MatrixXd Wn(W.rows(), b.count);
  for (int i = 0; i < b.count; ++i) Wn.col(i) = Wk.col(i) / Wk.col(i).norm();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Wn);
  const Eigen::VectorXd& s = svd.singularValues();
  b.condition = s[s.size() - 1] > 0.0 ? s[0] / s[s.size() - 1] : INFINITY;
  return b;
}

Eigen::VectorXd base_values(const BaseParameters& b, const ParamVector& theta) { return b.K * theta; }

Eigen::MatrixXd base_regressor(const BaseParameters& b, const Regressor& Y) {
  Eigen::MatrixXd Yb(4, b.count);
  for (int i = 0; i < b.count; ++i) Yb.col(i) = Y.col(b.kept[static_cast<std::size_t>(i)]);
  return Yb;
}

std::string base_name(const BaseParameters& b, int i) {
  std::string s = param_name(b.kept[static_cast<std::size_t>(i)]);
  for (const int d : b.regrouped) {
    const double c = b.K(i, d);
    if (std::abs(c) < 1e-12) continue;
    char buf[64];
    std::snprintf(buf, sizeof buf, " %s %.5g %s", c < 0 ? "-" : "+", std::abs(c), param_name(d));
    s += buf;
  }
  return s;
}

}  // namespace delta::model
