#include "excite.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

#include "delta/model/dynamics.hpp"

namespace delta::ident {
namespace {

using model::CartesianSample;
using model::Vec3;
using model::Vec4;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMaxJacobianCondition = 10.0;  ///< far from the singularities (test trajectory: 2.7)

std::vector<double> times_over_period(double period, int n) {
  std::vector<double> t(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) t[static_cast<std::size_t>(k)] = period * k / n;
  return t;
}

/// Fraction of the distance from home to a bound that x uses.
double toward(double x, double home, double lo, double hi) {
  if (x >= home) return hi > home ? (x - home) / (hi - home) : (x > home ? kInf : 0.0);
  return home > lo ? (home - x) / (home - lo) : kInf;
}

struct Use {
  double value = 0.0;
  std::string which;
  void take(double v, const char* w) {
    if (!(v <= value)) {  // NaN counts as violated
      value = std::isnan(v) ? kInf : v;
      which = w;
    }
  }
};

}  // namespace

FourierTrajectory::FourierTrajectory(const ExciteSpec& spec, const Eigen::VectorXd& x, double scale)
    : period_(spec.period), H_(spec.harmonics), home_(spec.home), phi_home_(spec.phi_home) {
  a_.setZero(4, H_);
  b_.setZero(4, H_);
  Eigen::VectorXd n1(H_), n2(H_);
  for (int k = 0; k < H_; ++k) {
    n1[k] = k + 1.0;
    n2[k] = (k + 1.0) * (k + 1.0);
  }
  for (int ax = 0; ax < 4; ++ax) {
    Eigen::VectorXd a = x.segment(ax * 2 * H_, H_);
    Eigen::VectorXd b = x.segment(ax * 2 * H_ + H_, H_);
    a -= (a.dot(n1) / n1.squaredNorm()) * n1;  // f'(0) = w sum k a_k = 0
    b -= (b.dot(n2) / n2.squaredNorm()) * n2;  // f''(0) = -w^2 sum k^2 b_k = 0
    const double s = ax < 3 ? scale : x[x.size() - 1] * scale;  // the last entry scales phi
    a_.row(ax) = s * a.transpose();
    b_.row(ax) = s * b.transpose();
  }
}

CartesianSample FourierTrajectory::at(double t) const {
  const double w = 2.0 * std::numbers::pi / period_;
  Vec4 f = Vec4::Zero(), fd = Vec4::Zero(), fdd = Vec4::Zero();
  for (int k = 0; k < H_; ++k) {
    const double wk = w * (k + 1);
    const double s = std::sin(wk * t), c = std::cos(wk * t);
    for (int ax = 0; ax < 4; ++ax) {
      const double a = a_(ax, k), b = b_(ax, k);
      f[ax] += a * s + b * (c - 1.0);
      fd[ax] += wk * (a * c - b * s);
      fdd[ax] += -wk * wk * (a * s + b * c);
    }
  }
  CartesianSample out;
  out.t = t;
  out.p = home_ + f.head<3>();
  out.pd = fd.head<3>();
  out.pdd = fdd.head<3>();
  out.phi = phi_home_ + f[3];
  out.phid = fd[3];
  out.phidd = fdd[3];
  return out;
}

LimitUse limit_use(const model::Params& P, const ExciteLimits& L, const FourierTrajectory& f,
                   const std::vector<double>& t) {
  const CartesianSample h = f.at(0.0);
  model::KinData kd0;
  Use u;
  if (!model::inverse_kinematics(P, h.p, kd0).ok()) return {kInf, "home pose out of reach"};
  for (const double tk : t) {
    const CartesianSample s = f.at(tk);
    for (int i = 0; i < 3; ++i) u.take(toward(s.p[i], h.p[i], L.box_min[i], L.box_max[i]), "workspace box");
    u.take(s.p.head<2>().norm() / L.radius, "workspace radius");
    u.take(toward(s.phi, h.phi, L.phi_min, L.phi_max), "phi range");
    u.take(s.pd.norm() / L.v_max, "pose speed (monitor.v_max)");
    u.take(s.pdd.norm() / L.a_max, "pose acceleration (monitor.a_max)");
    u.take(std::abs(s.phid) / L.phid_max, "phi speed (monitor.phid_max)");
    u.take(std::abs(s.phidd) / L.phidd_max, "phi acceleration (monitor.phidd_max)");
    model::KinData kd;
    if (!model::inverse_kinematics(P, s.p, kd).ok() || !model::differential_kinematics(P, s.pd, s.pdd, kd).ok())
      return {kInf, "out of reach"};
    u.take(model::condition_number(kd.J) / kMaxJacobianCondition, "near a singularity (cond J)");
    Vec4 tau;
    const model::MassModel mm = model::mass_model(P, model::Reduction::Full, 0.0, s.p);
    if (!model::inverse_dynamics(P, mm, kd, s.phid, s.phidd, tau).ok()) return {kInf, "singular"};
    for (int j = 0; j < 4; ++j) {
      const double q = j < 3 ? kd.q[j] : s.phi;
      const double q0 = j < 3 ? kd0.q[j] : h.phi;
      const double qd = j < 3 ? kd.qd[j] : s.phid;
      u.take(toward(q, q0, L.q_min[j], L.q_max[j]), "joint range");
      u.take(std::abs(qd) / L.qd_max[j], "joint speed");
      u.take(std::abs(tau[j]) / L.tau_max[j], "joint torque");
    }
  }
  return {u.value, u.which};
}

double excitation_condition(const model::Params& P, const model::BaseParameters& b, const FourierTrajectory& f,
                            const std::vector<double>& t) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(b.count, b.count);
  for (const double tk : t) {
    const CartesianSample s = f.at(tk);
    model::KinData kd;
    model::Regressor Y;
    if (!model::inverse_kinematics(P, s.p, kd).ok() || !model::differential_kinematics(P, s.pd, s.pdd, kd).ok() ||
        !model::regressor(P, b.reduction, kd, s.phid, s.phidd, Y).ok())
      return kInf;
    const Eigen::MatrixXd Yb = model::base_regressor(b, Y);
    A.noalias() += Yb.transpose() * Yb;
  }
  const Eigen::VectorXd d = A.diagonal();
  for (int i = 0; i < d.size(); ++i)
    if (!(d[i] > 0.0)) return kInf;
  const Eigen::VectorXd s = d.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd An = s.asDiagonal() * A * s.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(An, Eigen::EigenvaluesOnly);
  const Eigen::VectorXd& ev = es.eigenvalues();
  if (!(ev[0] > 0.0)) return kInf;
  return std::sqrt(ev[ev.size() - 1] / ev[0]);
}

namespace {

/// The largest factor on the xyz coefficients (phi kept at zero), then on phi's, with
/// every limit used at most `usage`; x's last entry is phi's factor relative to xyz's.
Eigen::VectorXd fit_to_limits(const model::Params& P, const ExciteLimits& L, const ExciteSpec& spec,
                              Eigen::VectorXd x, const std::vector<double>& t, double& scale) {
  auto largest = [&](const std::function<double(double)>& use_of) {
    double lo = 0.0, hi = 1e-3;
    while (use_of(hi) <= spec.usage && hi < 1e6) {
      lo = hi;
      hi *= 2.0;
    }
    if (hi >= 1e6) return lo;
    for (int it = 0; it < 30; ++it) {
      const double mid = 0.5 * (lo + hi);
      (use_of(mid) <= spec.usage ? lo : hi) = mid;
    }
    return lo;
  };
  x[x.size() - 1] = 0.0;
  scale = largest([&](double s) { return limit_use(P, L, FourierTrajectory(spec, x, s), t).use; });
  if (!(scale > 0.0)) return x;
  const double s_phi = largest([&](double r) {
    Eigen::VectorXd y = x;
    y[y.size() - 1] = r;
    return limit_use(P, L, FourierTrajectory(spec, y, scale), t).use;
  });
  x[x.size() - 1] = s_phi;
  return x;
}

}  // namespace

std::vector<CartesianSample> excitation_samples(const ExciteSpec& spec, const FourierTrajectory& f) {
  const double periods = std::ceil(spec.duration / spec.period - 1e-9);
  const auto n = static_cast<std::size_t>(std::llround(periods * spec.period / spec.sample));
  std::vector<CartesianSample> v;
  v.reserve(n + 1);
  for (std::size_t k = 0; k <= n; ++k) {
    CartesianSample s = f.at(static_cast<double>(k) * spec.sample);
    v.push_back(s);
  }
  // exactly at rest at home at both ends (the series gives it to rounding)
  for (CartesianSample* s : {&v.front(), &v.back()}) {
    const double t = s->t;
    *s = CartesianSample{};
    s->t = t;
    s->p = spec.home;
    s->phi = spec.phi_home;
  }
  return v;
}

ExciteResult optimise_excitation(const model::Params& P, model::Reduction red, const ExciteLimits& L,
                                 const ExciteSpec& spec, const std::function<void(int, double)>& progress) {
  if (!(spec.period > 0.0) || spec.harmonics < 2 || !(spec.sample > 0.0) || !(spec.duration > 0.0) ||
      !(spec.usage > 0.0 && spec.usage <= 1.0) || spec.evaluations < 1)
    throw std::runtime_error("excitation: period, sample > 0, harmonics >= 2, usage in (0, 1], evaluations >= 1");
  const model::BaseParameters b = model::base_parameters(P, red);
  const std::vector<double> coarse = times_over_period(spec.period, 25 * spec.harmonics);
  const int H = spec.harmonics, d = 8 * H + 1;
  std::mt19937_64 rng(spec.seed);
  std::normal_distribution<double> g(0.0, 1.0);
  // Coefficient k weighted 1/k^2: equal acceleration amplitudes over the harmonics to
  // start with (the positions then keep inside the workspace at larger accelerations).
  Eigen::VectorXd w(d);
  for (int ax = 0; ax < 4; ++ax)
    for (int k = 0; k < H; ++k) w[ax * 2 * H + k] = w[ax * 2 * H + H + k] = 1.0 / ((k + 1.0) * (k + 1.0));
  w[d - 1] = 0.0;
  auto evaluate = [&](const Eigen::VectorXd& x, Eigen::VectorXd& scaled, double& scale) {
    scaled = fit_to_limits(P, L, spec, x, coarse, scale);
    if (!(scale > 0.0)) return kInf;
    return excitation_condition(P, b, FourierTrajectory(spec, scaled, scale), coarse);
  };
  Eigen::VectorXd x(d), best_scaled;
  for (int i = 0; i < d; ++i) x[i] = w[i] * g(rng);
  double best_scale = 0.0;
  double best = evaluate(x, best_scaled, best_scale);
  const double first = best;
  double sigma = 0.3;
  int evals = 1;
  for (; evals < spec.evaluations; ++evals) {
    Eigen::VectorXd y(d);
    for (int i = 0; i < d; ++i) y[i] = x[i] + sigma * w[i] * g(rng);
    Eigen::VectorXd ys;
    double sc = 0.0;
    const double c = evaluate(y, ys, sc);
    if (c < best) {
      best = c;
      x = y;
      best_scaled = ys;
      best_scale = sc;
      sigma *= 1.5;
    } else {
      sigma *= std::pow(1.5, -0.25);  // the 1/5 success rule
    }
    if (progress && evals % 50 == 0) progress(evals, best);
  }
  if (!(best_scale > 0.0) || !std::isfinite(best))
    throw std::runtime_error("excitation: no amplitude keeps every limit (is the home pose inside the workspace?)");
  // The file's own samples: one period at the sample rate (the rest repeats it). Shrink
  // if a limit is exceeded between the optimiser's samples.
  ExciteResult r;
  const auto n_fine = static_cast<int>(std::llround(spec.period / spec.sample));
  const std::vector<double> fine = times_over_period(spec.period, std::max(n_fine, 1));
  double scale = best_scale;
  Eigen::VectorXd xs = best_scaled;
  LimitUse use = limit_use(P, L, FourierTrajectory(spec, xs, scale), fine);
  for (int it = 0; it < 50 && use.use > spec.usage; ++it) {
    scale *= 0.99;
    use = limit_use(P, L, FourierTrajectory(spec, xs, scale), fine);
  }
  if (use.use > spec.usage) throw std::runtime_error("excitation: cannot keep the limits at the file's sample rate");
  r.trajectory = FourierTrajectory(spec, xs, scale);
  r.use = use;
  r.condition = excitation_condition(P, b, r.trajectory, fine);
  r.evaluations = evals;
  r.initial_condition = first;
  return r;
}

}  // namespace delta::ident
