#include "fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "delta/config/robot.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/config/yaml.hpp"
#include "delta/model/dynamics.hpp"

namespace delta::ident {
namespace {

using model::Vec3;
using model::Vec4;

constexpr int kRunning = 3;  // control::SupervisorState::Running
constexpr double kStateCutoffFactor = 5.0;  ///< the states' low-pass at 5 x the cut-off

std::string where(const std::string& file, int line) { return file + ":" + std::to_string(line); }

double number(const std::string& s, const std::string& at, const std::string& col) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size()) throw IdentError(at + ": " + col + ": not a number: '" + s + "'");
  return v;
}

std::string fmt_g(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

// ---------------------------------------------------------------- telemetry

Telemetry read_telemetry(const std::string& path, const model::Params& P) {
  std::ifstream f(path);
  if (!f) throw IdentError(path + ": cannot open");
  std::string line;
  if (!std::getline(f, line)) throw IdentError(path + ": empty (expected the node's telemetry CSV)");
  std::erase(line, '\r');
  const std::vector<std::string> head = config::split_fields(line, ',');
  std::vector<std::string> missing;
  auto col = [&](const std::string& name) -> std::size_t {
    const auto it = std::find(head.begin(), head.end(), name);
    if (it == head.end()) {
      missing.push_back(name);
      return 0;
    }
    return static_cast<std::size_t>(it - head.begin());
  };
  const std::size_t c_t = col("t_s"), c_state = col("state");
  const std::array<std::size_t, 3> c_p{col("x"), col("y"), col("z")};
  std::array<std::size_t, 4> c_q{}, c_qd{}, c_tau{};
  for (std::size_t i = 0; i < 4; ++i) {
    const std::string k = std::to_string(i + 1);
    c_q[i] = col("q" + k);
    c_qd[i] = col("qd" + k);
    c_tau[i] = col("tau" + k);
  }
  if (!missing.empty()) {
    std::string m;
    for (const auto& x : missing) m += (m.empty() ? "" : ", ") + x;
    throw IdentError(path + ":1: missing column(s) " + m +
                     " (fit needs t_s, state, x, y, z, q1..q4, qd1..qd4, tau1..tau4 of the node's telemetry)");
  }
  Telemetry tel;
  tel.file = path;
  Segment seg;
  double last_t = -1.0;
  std::vector<double> steps;
  int ln = 1;
  double worst_fk = 0.0;
  int worst_fk_line = 0;
  auto close_segment = [&] {
    if (!seg.t.empty()) tel.segments.push_back(std::move(seg));
    seg = Segment{};
  };
  while (std::getline(f, line)) {
    ++ln;
    std::erase(line, '\r');
    if (line.empty()) continue;
    const std::vector<std::string> v = config::split_fields(line, ',');
    const std::string at = where(path, ln);
    if (v.size() != head.size())
      throw IdentError(at + ": " + std::to_string(v.size()) + " fields, the header has " + std::to_string(head.size()));
    const double state = number(v[c_state], at, "state");
    if (static_cast<int>(state) != kRunning) {
      close_segment();
      continue;
    }
    auto get = [&](std::size_t c, const std::string& name) {
      const double x = number(v[c], at, name);
      if (!std::isfinite(x)) {
        std::string m = at;
        m.append(": ").append(name).append(": not finite (").append(v[c]).append(")");
        throw IdentError(m);
      }
      return x;
    };
    const double t = get(c_t, "t_s");
    Vec4 q, qd, tau;
    for (std::size_t i = 0; i < 4; ++i) {
      const std::string k = std::to_string(i + 1);
      q[static_cast<Eigen::Index>(i)] = get(c_q[i], "q" + k);
      qd[static_cast<Eigen::Index>(i)] = get(c_qd[i], "qd" + k);
      tau[static_cast<Eigen::Index>(i)] = get(c_tau[i], "tau" + k);
    }
    const Vec3 p_node(get(c_p[0], "x"), get(c_p[1], "y"), get(c_p[2], "z"));
    Vec3 p;
    if (!model::forward_kinematics(P, q.head<3>(), p).ok())
      throw IdentError(at + ": q1..q3 have no forward kinematics with this robot's geometry (another robot?)");
    const double e = (p - p_node).norm();
    if (e > worst_fk) {
      worst_fk = e;
      worst_fk_line = ln;
    }
    if (last_t >= 0.0 && !seg.t.empty()) steps.push_back(t - last_t);
    last_t = t;
    seg.t.push_back(t);
    seg.q.push_back(q);
    seg.qd.push_back(qd);
    seg.tau.push_back(tau);
    seg.line.push_back(ln);
    ++tel.rows;
  }
  close_segment();
  if (tel.rows == 0) throw IdentError(path + ": no rows in the running state (state 3)");
  if (worst_fk > 1e-6)
    throw IdentError(where(path, worst_fk_line) + ": telemetry of another robot: its x, y, z are " + fmt_g(worst_fk) +
                     " m from the forward kinematics of its q1..q3 with this configuration's geometry (allowed 1e-6 m)");
  if (steps.empty()) throw IdentError(path + ": a single running row");
  std::vector<double> s = steps;
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
  tel.period = s[s.size() / 2];
  if (!(tel.period > 0.0)) throw IdentError(path + ": t_s does not increase");
  for (const Segment& g : tel.segments)
    for (std::size_t k = 1; k < g.t.size(); ++k)
      if (std::abs(g.t[k] - g.t[k - 1] - tel.period) > 1e-3 * tel.period)
        throw IdentError(where(path, g.line[k]) + ": t_s: step " + fmt_g(g.t[k] - g.t[k - 1]) + " s, the period is " +
                         fmt_g(tel.period) + " s (rows missing? telemetry.decimation must be 1)");
  return tel;
}

// ---------------------------------------------------------------- filtering

std::vector<double> zero_phase_lowpass(const std::vector<double>& x, double cutoff, double rate) {
  const std::size_t n = x.size();
  if (n < 2) return x;
  const double K = std::tan(std::numbers::pi * cutoff / rate);
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * K + K * K);
  const double b0 = K * K * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (K * K - 1.0) * norm, a2 = (1.0 - std::numbers::sqrt2 * K + K * K) * norm;
  const auto pad = std::min<std::size_t>(n - 1, static_cast<std::size_t>(std::ceil(3.0 * rate / cutoff)));
  std::vector<double> y(n + 2 * pad);
  for (std::size_t k = 0; k < pad; ++k) y[k] = 2.0 * x[0] - x[pad - k];
  for (std::size_t k = 0; k < n; ++k) y[pad + k] = x[k];
  for (std::size_t k = 0; k < pad; ++k) y[pad + n + k] = 2.0 * x[n - 1] - x[n - 2 - k];
  auto pass = [&](auto begin, auto end) {
    // direct form II transposed, started in the steady state of the first value
    const double u = *begin;
    double z2 = (b2 - a2) * u, z1 = (b1 - a1) * u + z2;
    for (auto it = begin; it != end; ++it) {
      const double in = *it;
      const double out = b0 * in + z1;
      z1 = b1 * in - a1 * out + z2;
      z2 = b2 * in - a2 * out;
      *it = out;
    }
  };
  pass(y.begin(), y.end());
  pass(y.rbegin(), y.rend());
  return {y.begin() + static_cast<std::ptrdiff_t>(pad), y.begin() + static_cast<std::ptrdiff_t>(pad + n)};
}

// ---------------------------------------------------------------- preparation

Prepared prepare(const model::Params& P, model::Reduction red, const std::vector<Telemetry>& runs,
                 const FitOptions& o) {
  Prepared d;
  std::vector<Eigen::MatrixXd> blocks, nears;
  std::vector<Eigen::VectorXd> taus;
  std::size_t total = 0;
  // the neighbours kept for the time offset lie inside the trimmed margin
  static_assert(kMaxDelayPeriods >= 1);
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const Telemetry& tel = runs[r];
    const double rate = 1.0 / tel.period;
    if (!(o.cutoff > 0.0 && o.cutoff < 0.45 * rate))
      throw IdentError(tel.file + ": --cutoff " + fmt_g(o.cutoff) + " Hz must be below 0.45 x the sample rate " +
                       fmt_g(rate) + " Hz");
    const auto trim = static_cast<std::size_t>(std::ceil(1.5 * rate / o.cutoff));
    // The states only lose their noise (a wider band: Y of filtered states is not the
    // filtered Y, so the motion itself must pass unchanged); the torque and Y are then
    // filtered alike at the cut-off.
    const double state_cutoff = std::min(kStateCutoffFactor * o.cutoff, 0.45 * rate);
    for (const Segment& g : tel.segments) {
      const std::size_t n = g.t.size();
      if (n <= 2 * trim + 2) continue;
      std::array<std::vector<double>, 4> q, qd, qdd;
      for (int j = 0; j < 4; ++j) {
        std::vector<double> a(n), b(n);
        for (std::size_t k = 0; k < n; ++k) {
          a[k] = g.q[k][j];
          b[k] = g.qd[k][j];
        }
        q[static_cast<std::size_t>(j)] = zero_phase_lowpass(a, state_cutoff, rate);
        qd[static_cast<std::size_t>(j)] = zero_phase_lowpass(b, state_cutoff, rate);
        std::vector<double>& acc = qdd[static_cast<std::size_t>(j)];
        acc.resize(n);
        const std::vector<double>& v = qd[static_cast<std::size_t>(j)];
        // five-point central difference (error (w h)^4 / 30: 3e-7 at 6 Hz and 2 ms), the
        // ends (trimmed away below) by the nearest difference
        for (std::size_t k = 2; k + 2 < n; ++k)
          acc[k] = (v[k - 2] - 8.0 * v[k - 1] + 8.0 * v[k + 1] - v[k + 2]) * rate / 12.0;
        acc[0] = acc[1] = (v[1] - v[0]) * rate;
        acc[n - 1] = acc[n - 2] = (v[n - 1] - v[n - 2]) * rate;
      }
      // The full regressor per sample, then every entry and the torque filtered alike.
      Eigen::MatrixXd Y(static_cast<Eigen::Index>(n), 4 * model::kParamCount);
      Eigen::MatrixXd T(static_cast<Eigen::Index>(n), 4);
      for (std::size_t k = 0; k < n; ++k) {
        const auto i = static_cast<Eigen::Index>(k);
        model::KinData kd;
        const Vec3 qk(q[0][k], q[1][k], q[2][k]), qdk(qd[0][k], qd[1][k], qd[2][k]), qddk(qdd[0][k], qdd[1][k], qdd[2][k]);
        model::Regressor R;
        if (!model::joint_motion_kinematics(P, qk, qdk, qddk, kd).ok() ||
            !model::regressor(P, red, kd, qd[3][k], qdd[3][k], R).ok())
          throw IdentError(where(tel.file, g.line[k]) + ": the measured state has no model (out of reach or singular)");
        for (int c = 0; c < model::kParamCount; ++c)
          for (int j = 0; j < 4; ++j) Y(i, 4 * c + j) = R(j, c);
        T.row(i) = g.tau[k].transpose();
        d.max_phid = std::max(d.max_phid, std::abs(qd[3][k]));
        d.max_phidd = std::max(d.max_phidd, std::abs(qdd[3][k]));
      }
      auto filter_cols = [&](Eigen::MatrixXd& M) {
        std::vector<double> c(n);
        for (Eigen::Index col = 0; col < M.cols(); ++col) {
          if (M.col(col).isZero(0.0)) continue;  // an entry the model never has (e.g. phi's column on a crank)
          for (std::size_t k = 0; k < n; ++k) c[k] = M(static_cast<Eigen::Index>(k), col);
          const std::vector<double> fc = zero_phase_lowpass(c, o.cutoff, rate);
          for (std::size_t k = 0; k < n; ++k) M(static_cast<Eigen::Index>(k), col) = fc[k];
        }
      };
      filter_cols(Y);
      filter_cols(T);
      const std::size_t m = n - 2 * trim;
      Eigen::MatrixXd B(static_cast<Eigen::Index>(4 * m), model::kParamCount);
      Eigen::VectorXd tv(static_cast<Eigen::Index>(4 * m));
      Eigen::MatrixXd near(static_cast<Eigen::Index>(4 * m), 2 * kMaxDelayPeriods + 1);
      for (std::size_t k = 0; k < m; ++k) {
        const auto src = static_cast<Eigen::Index>(k + trim);
        for (int j = 0; j < 4; ++j) {
          const auto row = static_cast<Eigen::Index>(4 * k) + j;
          for (int c = 0; c < model::kParamCount; ++c) B(row, c) = Y(src, 4 * c + j);
          tv[row] = T(src, j);
          for (int o2 = -kMaxDelayPeriods; o2 <= kMaxDelayPeriods; ++o2) near(row, o2 + kMaxDelayPeriods) = T(src + o2, j);
        }
        d.t.push_back(g.t[k + trim]);
        d.run.push_back(static_cast<int>(r));
      }
      blocks.push_back(std::move(B));
      taus.push_back(std::move(tv));
      nears.push_back(std::move(near));
      total += m;
    }
    d.period.push_back(tel.period);
  }
  d.W.resize(static_cast<Eigen::Index>(4 * total), model::kParamCount);
  d.tau.resize(static_cast<Eigen::Index>(4 * total));
  d.tau_near.resize(static_cast<Eigen::Index>(4 * total), 2 * kMaxDelayPeriods + 1);
  Eigen::Index at = 0;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    d.W.middleRows(at, blocks[b].rows()) = blocks[b];
    d.tau.segment(at, taus[b].size()) = taus[b];
    d.tau_near.middleRows(at, nears[b].rows()) = nears[b];
    at += blocks[b].rows();
  }
  return d;
}

namespace {

constexpr int kNear = 2 * kMaxDelayPeriods + 1;

/// Lagrange weights at u (sample periods) through the nodes -kMaxDelayPeriods..+kMaxDelayPeriods.
std::array<double, kNear> shift_weights(double delay, double period) {
  const double u = delay / period;
  if (!(std::abs(u) <= kMaxDelayPeriods + 1e-9))
    throw IdentError("torque time offset " + fmt_g(delay * 1e3) + " ms is beyond " + std::to_string(kMaxDelayPeriods) +
                     " sample periods");
  std::array<double, kNear> w{};
  for (int m = 0; m < kNear; ++m) {
    double v = 1.0;
    for (int i = 0; i < kNear; ++i)
      if (i != m) v *= (u - (i - kMaxDelayPeriods)) / static_cast<double>(m - i);
    w[static_cast<std::size_t>(m)] = v;
  }
  return w;
}

}  // namespace

Eigen::VectorXd Prepared::tau_at(double delay) const {
  if (delay == 0.0) return tau;
  Eigen::VectorXd out(tau.size());
  std::vector<std::array<double, kNear>> wr;
  wr.reserve(period.size());
  for (const double T : period) wr.push_back(shift_weights(delay, T));
  for (Eigen::Index row = 0; row < tau.size(); ++row) {
    const auto& w = wr[static_cast<std::size_t>(run[static_cast<std::size_t>(row / 4)])];
    double v = 0.0;
    for (int m = 0; m < kNear; ++m) v += w[static_cast<std::size_t>(m)] * tau_near(row, m);
    out[row] = v;
  }
  return out;
}

// ---------------------------------------------------------------- solving

Eigen::VectorXd nnls_normal(const Eigen::MatrixXd& A, const Eigen::VectorXd& c) {
  const Eigen::Index n = c.size();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<bool> free(static_cast<std::size_t>(n), false);
  const double tol = 1e-12 * std::max(1.0, c.cwiseAbs().maxCoeff());
  auto solve_free = [&]() {
    std::vector<Eigen::Index> idx;
    for (Eigen::Index i = 0; i < n; ++i)
      if (free[static_cast<std::size_t>(i)]) idx.push_back(i);
    const auto m = static_cast<Eigen::Index>(idx.size());
    Eigen::MatrixXd Af(m, m);
    Eigen::VectorXd cf(m);
    for (Eigen::Index a = 0; a < m; ++a) {
      cf[a] = c[idx[static_cast<std::size_t>(a)]];
      for (Eigen::Index b = 0; b < m; ++b) Af(a, b) = A(idx[static_cast<std::size_t>(a)], idx[static_cast<std::size_t>(b)]);
    }
    const Eigen::VectorXd sf = Af.ldlt().solve(cf);
    Eigen::VectorXd s = Eigen::VectorXd::Zero(n);
    for (Eigen::Index a = 0; a < m; ++a) s[idx[static_cast<std::size_t>(a)]] = sf[a];
    return s;
  };
  for (int outer = 0; outer < 3 * n + 10; ++outer) {
    const Eigen::VectorXd w = c - A * x;  // minus the gradient
    Eigen::Index j = -1;
    double best = tol;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!free[static_cast<std::size_t>(i)] && w[i] > best) {
        best = w[i];
        j = i;
      }
    if (j < 0) break;
    free[static_cast<std::size_t>(j)] = true;
    for (int inner = 0; inner < 3 * n + 10; ++inner) {
      const Eigen::VectorXd s = solve_free();
      bool feasible = true;
      double alpha = 1.0;
      for (Eigen::Index i = 0; i < n; ++i)
        if (free[static_cast<std::size_t>(i)] && s[i] <= 0.0) {
          feasible = false;
          alpha = std::min(alpha, x[i] / (x[i] - s[i]));
        }
      if (feasible) {
        x = s;
        break;
      }
      x += alpha * (s - x);
      for (Eigen::Index i = 0; i < n; ++i)
        if (free[static_cast<std::size_t>(i)] && x[i] <= 1e-15 * std::max(1.0, std::abs(s[i]))) {
          free[static_cast<std::size_t>(i)] = false;
          x[i] = 0.0;
        }
    }
  }
  return x;
}

namespace {

/// The regrouped parameters kept at the nominal values, reduced so that every kept
/// parameter stays >= 0; the physical parameter vector of base values `vb`.
model::ParamVector physical_from_base(const model::BaseParameters& b, const Eigen::VectorXd& vb,
                                      const model::ParamVector& nominal, std::vector<std::string>& notes) {
  model::ParamVector th = nominal;
  for (const int d : b.regrouped) {
    double v = std::max(0.0, nominal[d]);
    for (int i = 0; i < b.count; ++i) {
      const double k = b.K(i, d);
      if (k > 0.0 && vb[i] - k * v < 0.0) v = std::max(0.0, vb[i] / k);
    }
    if (v != nominal[d]) {
      notes.push_back(std::string(model::param_name(d)) + " (not identifiable) reduced from " + fmt_g(nominal[d]) +
                      " to " + fmt_g(v) + " to keep the others >= 0");
    } else {
      notes.push_back(std::string(model::param_name(d)) + " is not identifiable: kept at the configuration's " +
                      fmt_g(v));
    }
    th[d] = v;
  }
  for (int i = 0; i < b.count; ++i) {
    double v = vb[i];
    for (const int d : b.regrouped) v -= b.K(i, d) * th[d];
    th[b.kept[static_cast<std::size_t>(i)]] = std::max(0.0, v);
  }
  return th;
}

model::Params with_parameters(const model::Params& nominal, const model::ParamVector& th, double payload,
                              std::vector<std::string>& notes) {
  model::RawParams raw = nominal.raw;
  model::Inertia& in = raw.inertia;
  in.m_P = th[model::kParMP] - payload;
  if (in.m_P < 0.0) {
    notes.push_back("m_P came out below the payload of the runs (" + fmt_g(th[model::kParMP]) + " kg < " +
                    fmt_g(payload) + " kg): set to 0");
    in.m_P = 0.0;
  }
  in.payload = nominal.raw.inertia.payload;
  in.m_BC = th[model::kParMBC];
  in.Theta_BC = th[model::kParThetaBC];
  in.m_T = th[model::kParMT];
  in.Theta_T = th[model::kParThetaT];
  in.Theta_Tphi = th[model::kParThetaTphi];
  const double first = th[model::kParMABlAB], theta_ab = th[model::kParThetaAB];
  const double l = nominal.raw.inertia.l_AB;
  if (first <= 0.0) {
    in.m_AB = 0.0;
    in.Theta_motor = theta_ab;
  } else if (l > 0.0 && theta_ab - first * l >= 0.0) {
    in.l_AB = l;
    in.m_AB = first / l;
    in.Theta_motor = theta_ab - first * l;
  } else {
    in.l_AB = theta_ab / first;
    in.m_AB = first * first / theta_ab;
    in.Theta_motor = 0.0;
    notes.push_back("Theta_AB < m_AB l_AB^2 at the configuration's l_AB: l_AB = Theta_AB / (m_AB l_AB) = " +
                    fmt_g(in.l_AB) + " m, Theta_motor = 0");
  }
  for (std::size_t j = 0; j < 4; ++j) {
    raw.friction.viscous[j] = th[model::kParViscous + static_cast<int>(j)];
    raw.friction.coulomb[j] = th[model::kParCoulomb + static_cast<int>(j)];
  }
  model::Params out;
  model::ParamError err;
  if (!model::make_params(raw, out, err)) throw IdentError("identified parameters invalid: " + err.key + ": " + err.reason);
  return out;
}

}  // namespace

FitResult fit(const model::Params& nominal, model::Reduction red, const Prepared& d, const FitOptions& o) {
  FitResult r;
  r.samples = d.samples();
  if (r.samples < o.min_samples)
    throw IdentError("too few samples: " + std::to_string(r.samples) + " running samples after filtering (at least " +
                     std::to_string(o.min_samples) + ")");
  r.base = model::base_parameters(nominal, red);
  const model::BaseParameters& b = r.base;
  const Eigen::Index nb = b.count;
  const Eigen::Index rows = d.W.rows();
  // Base regressor, and which columns belong to the fourth axis (rows 3 only).
  Eigen::MatrixXd Wb(rows, nb);
  for (Eigen::Index i = 0; i < nb; ++i) Wb.col(i) = d.W.col(b.kept[static_cast<std::size_t>(i)]);
  r.fourth_axis = d.max_phidd >= 1.0 || d.max_phid >= 0.1;
  r.fitted.assign(static_cast<std::size_t>(nb), true);
  const model::ParamVector th_nom = model::parameter_vector(nominal, 0.0);
  r.nominal = model::base_values(b, th_nom);
  for (Eigen::Index i = 0; i < nb; ++i) {
    const int k = b.kept[static_cast<std::size_t>(i)];
    const bool phi = k == model::kParThetaTphi || k == model::kParViscous + 3 || k == model::kParCoulomb + 3;
    if (phi && !r.fourth_axis) r.fitted[static_cast<std::size_t>(i)] = false;
  }
  // The measured torque at a time offset, less the share of what is not fitted (its
  // nearly zero share, at the configuration's value).
  auto shifted = [&](double delay) {
    Eigen::VectorXd t = d.tau_at(delay);
    for (Eigen::Index i = 0; i < nb; ++i)
      if (!r.fitted[static_cast<std::size_t>(i)]) t -= Wb.col(i) * r.nominal[i];
    return t;
  };
  Eigen::VectorXd tau = shifted(o.estimate_delay ? 0.0 : o.torque_delay);
  if (!r.fourth_axis)
    r.notes.push_back("the fourth axis did not move (|phidd| < 1 rad/s^2, |phid| < 0.1 rad/s): Theta_Tphi, b_4, c_4 kept");
  std::vector<Eigen::Index> fi;
  for (Eigen::Index i = 0; i < nb; ++i)
    if (r.fitted[static_cast<std::size_t>(i)]) fi.push_back(i);
  const auto nf = static_cast<Eigen::Index>(fi.size());
  Eigen::MatrixXd Wf(rows, nf);
  for (Eigen::Index a = 0; a < nf; ++a) Wf.col(a) = Wb.col(fi[static_cast<std::size_t>(a)]);
  // Rows of an unexcited fourth axis carry nothing to fit.
  const auto n = static_cast<Eigen::Index>(r.samples);
  // the rows of joint j: every fourth row of Wf and tau
  using Rows = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::Stride<Eigen::Dynamic, 4>>;
  using Elems = Eigen::Map<const Eigen::VectorXd, 0, Eigen::InnerStride<4>>;
  auto joint_rows = [&](int j) { return Rows(Wf.data() + j, n, nf, Eigen::Stride<Eigen::Dynamic, 4>(Wf.outerStride(), 4)); };
  std::array<Eigen::MatrixXd, 4> Aj;
  std::array<Eigen::VectorXd, 4> cj;
  std::array<double, 4> tj{};
  const int joints = r.fourth_axis ? 4 : 3;
  for (int j = 0; j < joints; ++j) Aj[static_cast<std::size_t>(j)].noalias() = joint_rows(j).transpose() * joint_rows(j);
  auto torque_sides = [&]() {  // c_j = Y_j' tau_j, t_j = |tau_j|^2 of the current tau
    for (int j = 0; j < joints; ++j) {
      const Elems t(tau.data() + j, n);
      cj[static_cast<std::size_t>(j)].noalias() = joint_rows(j).transpose() * t;
      tj[static_cast<std::size_t>(j)] = t.squaredNorm();
    }
  };
  torque_sides();
  auto residual_ms = [&](int j, const Eigen::VectorXd& x) {
    const auto u = static_cast<std::size_t>(j);
    return std::max(0.0, (tj[u] - 2.0 * x.dot(cj[u]) + x.dot(Aj[u] * x)) / static_cast<double>(n));
  };
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nf, nf);
  Eigen::VectorXd c = Eigen::VectorXd::Zero(nf);
  std::array<double, 4> w{};
  auto weighted = [&](const std::array<double, 4>& wt) {
    A.setZero();
    c.setZero();
    for (int j = 0; j < joints; ++j) {
      A += wt[static_cast<std::size_t>(j)] * Aj[static_cast<std::size_t>(j)];
      c += wt[static_cast<std::size_t>(j)] * cj[static_cast<std::size_t>(j)];
    }
  };
  // Pass 1: unweighted; the weights of pass 2: joint j 1 / sigma_j^2.
  auto weights_from_pass1 = [&]() {
    weighted({1.0, 1.0, 1.0, 1.0});
    const Eigen::VectorXd x1 = nnls_normal(A, c);
    for (int j = 0; j < joints; ++j) {
      const double s2 = residual_ms(j, x1);
      const double floor = 1e-12 * tj[static_cast<std::size_t>(j)] / static_cast<double>(n) + 1e-24;
      w[static_cast<std::size_t>(j)] = 1.0 / std::max(s2, floor);
    }
  };
  weights_from_pass1();
  r.torque_delay = o.estimate_delay ? 0.0 : o.torque_delay;
  if (o.estimate_delay) {
    // The time offset: the minimum of the weighted residual (weights of offset 0) over
    // the range the data hold, a grid then a golden-section search around its best point.
    const double bound = kMaxDelayPeriods * *std::min_element(d.period.begin(), d.period.end());
    // tau(delay) = sum_m L_m(delay) near_m + share (the unfitted share) on each run's rows,
    // so Y_j' tau_j and |tau_j|^2 are sums over the runs of L' P and L' G L with the
    // projections P = Y_j' [near share] and Grams G = [near share]' [near share] of the run's
    // rows of joint j, made once: a point of the search costs no pass over the data.
    const Eigen::VectorXd share = shifted(0.0) - d.tau;
    std::vector<std::pair<Eigen::Index, Eigen::Index>> spans;  // per run: [first, end) sample
    for (std::size_t k = 0; k < d.samples(); ++k) {
      const auto rr = static_cast<std::size_t>(d.run[k]);
      if (spans.size() <= rr) spans.resize(rr + 1, {0, 0});
      if (spans[rr].second == 0) spans[rr].first = static_cast<Eigen::Index>(k);
      spans[rr].second = static_cast<Eigen::Index>(k) + 1;
    }
    std::vector<std::array<Eigen::MatrixXd, 4>> Pr(spans.size()), Gr(spans.size());
    for (std::size_t rr = 0; rr < spans.size(); ++rr) {
      const Eigen::Index k0 = spans[rr].first, m = spans[rr].second - spans[rr].first;
      if (m <= 0) continue;
      for (int j = 0; j < joints; ++j) {
        Eigen::MatrixXd Nj(m, kNear + 1);
        for (Eigen::Index k = 0; k < m; ++k) {
          const Eigen::Index row = 4 * (k0 + k) + j;
          Nj.row(k).head(kNear) = d.tau_near.row(row);
          Nj(k, kNear) = share[row];
        }
        const Rows Yall = joint_rows(j);
        Pr[rr][static_cast<std::size_t>(j)].noalias() = Yall.middleRows(k0, m).transpose() * Nj;
        Gr[rr][static_cast<std::size_t>(j)].noalias() = Nj.transpose() * Nj;
      }
    }
    auto chi2_at = [&](double delay, bool keep_sigma) {
      for (int j = 0; j < joints; ++j) {
        cj[static_cast<std::size_t>(j)].setZero(nf);
        tj[static_cast<std::size_t>(j)] = 0.0;
      }
      for (std::size_t rr = 0; rr < spans.size(); ++rr) {
        if (spans[rr].second <= spans[rr].first) continue;
        const auto sw = shift_weights(delay, d.period[rr]);
        Eigen::VectorXd l(kNear + 1);
        for (int m = 0; m < kNear; ++m) l[m] = sw[static_cast<std::size_t>(m)];
        l[kNear] = 1.0;
        for (int j = 0; j < joints; ++j) {
          cj[static_cast<std::size_t>(j)] += Pr[rr][static_cast<std::size_t>(j)] * l;
          tj[static_cast<std::size_t>(j)] += l.dot(Gr[rr][static_cast<std::size_t>(j)] * l);
        }
      }
      weighted(w);
      const Eigen::VectorXd xd = nnls_normal(A, c);
      double sum = 0.0;
      for (int j = 0; j < joints; ++j) {
        const double ms = residual_ms(j, xd);
        sum += w[static_cast<std::size_t>(j)] * ms;
        if (keep_sigma) r.sigma_no_delay[j] = std::sqrt(ms);
      }
      return sum;
    };
    chi2_at(0.0, true);
    constexpr int kGrid = 40;
    double best = 0.0, best_chi = std::numeric_limits<double>::infinity();
    const double step = 2.0 * bound / kGrid;
    for (int g = 0; g <= kGrid; ++g) {
      const double dl = -bound + step * g;
      const double v = chi2_at(dl, false);
      if (v < best_chi) {
        best_chi = v;
        best = dl;
      }
    }
    double lo = std::max(-bound, best - step), hi = std::min(bound, best + step);
    const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = hi - gr * (hi - lo), x2 = lo + gr * (hi - lo);
    double f1 = chi2_at(x1, false), f2 = chi2_at(x2, false);
    for (int it = 0; it < 40; ++it) {
      if (f1 < f2) {
        hi = x2;
        x2 = x1;
        f2 = f1;
        x1 = hi - gr * (hi - lo);
        f1 = chi2_at(x1, false);
      } else {
        lo = x1;
        x1 = x2;
        f1 = f2;
        x2 = lo + gr * (hi - lo);
        f2 = chi2_at(x2, false);
      }
    }
    r.torque_delay = 0.5 * (lo + hi);
    r.delay_estimated = true;
    r.delay_bound = bound;
    if (std::abs(r.torque_delay) > bound - 0.5 * step)
      r.notes.push_back("the torque time offset is at the edge of its range (" + fmt_g(r.torque_delay * 1e3) +
                        " ms): the telemetry's torque and states may be misaligned by more than " +
                        std::to_string(kMaxDelayPeriods) + " samples");
    tau = shifted(r.torque_delay);
    torque_sides();
    weights_from_pass1();
  }
  weighted(w);
  // Excitation: condition number of the column-normalised weighted base regressor.
  {
    const Eigen::VectorXd dg = A.diagonal();
    for (Eigen::Index a = 0; a < nf; ++a)
      if (!(dg[a] > 0.0))
        throw IdentError(std::string("too little excitation: the data do not move ") +
                         model::base_name(b, static_cast<int>(fi[static_cast<std::size_t>(a)])) + " at all");
    const Eigen::VectorXd s = dg.cwiseSqrt().cwiseInverse();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(s.asDiagonal() * A * s.asDiagonal(), Eigen::EigenvaluesOnly);
    const Eigen::VectorXd& ev = es.eigenvalues();
    r.condition = ev[0] > 0.0 ? std::sqrt(ev[nf - 1] / ev[0]) : std::numeric_limits<double>::infinity();
  }
  if (!(r.condition <= o.max_condition))
    throw IdentError("too little excitation: condition number " + fmt_g(r.condition) +
                     " of the base regressor is above " + fmt_g(o.max_condition) +
                     " (run an excitation trajectory: delta-ident excite)");
  const Eigen::VectorXd x = nnls_normal(A, c);
  // Standard errors of the weighted problem (free parameters).
  double chi2 = 0.0;
  for (int j = 0; j < joints; ++j) {
    const double ms = residual_ms(j, x);
    r.sigma[j] = std::sqrt(ms);
    r.torque_rms[j] = std::sqrt(tj[static_cast<std::size_t>(j)] / static_cast<double>(n));
    chi2 += w[static_cast<std::size_t>(j)] * ms * static_cast<double>(n);
  }
  const double dof = std::max(1.0, static_cast<double>(joints) * static_cast<double>(n) - static_cast<double>(nf));
  const Eigen::MatrixXd cov = (chi2 / dof) * A.inverse();
  r.value = r.nominal;
  r.se = Eigen::VectorXd::Zero(nb);
  r.at_bound.assign(static_cast<std::size_t>(nb), false);
  for (Eigen::Index a = 0; a < nf; ++a) {
    const Eigen::Index i = fi[static_cast<std::size_t>(a)];
    r.value[i] = x[a];
    r.se[i] = std::sqrt(std::max(0.0, cov(a, a)));
    r.at_bound[static_cast<std::size_t>(i)] = x[a] == 0.0;
  }
  const model::ParamVector th = physical_from_base(b, r.value, th_nom, r.notes);
  for (const int k : b.absent)
    r.notes.push_back(std::string(model::param_name(k)) + " has no effect at this reduction level: kept");
  r.identified = with_parameters(nominal, th, o.payload, r.notes);
  return r;
}

namespace {

void error_measures(Prediction& p) {
  const std::size_t n = p.t.size();
  p.peak = 0.0;
  for (std::size_t k = 0; k < n; ++k) p.peak = std::max(p.peak, p.measured[k].head<3>().cwiseAbs().maxCoeff());
  p.rms.setZero();
  p.e_max = 0.0;
  double se = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec4 e = p.predicted[k] - p.measured[k];
    p.rms += e.cwiseProduct(e);
    const double E = e.head<3>().cwiseAbs().sum() / p.peak;
    p.e_max = std::max(p.e_max, E);
    se += E * E;
  }
  if (n > 0) {
    p.rms = (p.rms / static_cast<double>(n)).cwiseSqrt();
    p.e_rms = std::sqrt(se / static_cast<double>(n));
  }
}

}  // namespace

Prediction predict(const model::Params& P, model::Reduction red, const std::vector<Telemetry>& runs,
                   const FitOptions& o) {
  const Prepared d = prepare(P, red, runs, o);
  Prediction p;
  const model::ParamVector th = model::parameter_vector(P, o.payload);
  const Eigen::VectorXd pred = d.W * th;
  const std::size_t n = d.samples();
  p.t = d.t;
  p.measured.resize(n);
  p.predicted.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    p.measured[k] = d.tau.segment<4>(static_cast<Eigen::Index>(4 * k));
    p.predicted[k] = pred.segment<4>(static_cast<Eigen::Index>(4 * k));
  }
  error_measures(p);
  return p;
}

Prediction prediction_error(const Prediction& a, const Prediction& ref) {
  Prediction p = a;
  p.measured = ref.predicted;
  error_measures(p);
  return p;
}

// ---------------------------------------------------------------- output

std::string with_robot_section(const std::string& yaml, const model::Params& P,
                               const std::vector<std::string>& comment) {
  std::vector<std::string> lines;
  {
    std::istringstream in(yaml);
    std::string l;
    while (std::getline(in, l)) lines.push_back(l);
  }
  auto top_level_key = [](const std::string& l) {
    return !l.empty() && l[0] != ' ' && l[0] != '\t' && l[0] != '#' && l[0] != '-';
  };
  std::size_t begin = lines.size();
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (lines[i].rfind("robot:", 0) == 0) {
      begin = i;
      break;
    }
  if (begin == lines.size()) throw IdentError("the configuration has no top-level robot: section");
  std::size_t end = begin + 1;
  while (end < lines.size() && !top_level_key(lines[end])) ++end;
  // Comment and empty lines at column 0 right before the next section belong to it.
  while (end > begin + 1 && (lines[end - 1].empty() || lines[end - 1][0] == '#')) --end;
  const model::Geometry& g = P.raw.geometry;
  const model::Inertia& m = P.raw.inertia;
  const model::Friction& f = P.raw.friction;
  auto arr = [](const auto& a) {
    std::string s = "[";
    for (std::size_t i = 0; i < a.size(); ++i) s += (i ? ", " : "") + fmt_g(a[i]);
    return s + "]";
  };
  std::vector<std::string> out(lines.begin(), lines.begin() + static_cast<std::ptrdiff_t>(begin));
  out.push_back("robot:");
  for (const std::string& c : comment) out.push_back("  # " + c);
  struct Key {
    const char* name;
    std::string value;
    const char* unit;
  };
  auto block = [&](const char* name, std::initializer_list<Key> keys) {
    out.push_back(std::string("  ") + name + ":");
    for (const Key& k : keys) out.push_back(std::string("    ") + k.name + ": " + k.value + "  # [" + k.unit + "]");
  };
  block("geometry", {{"r_a", fmt_g(g.r_a), "m"},
                     {"r_b", fmt_g(g.r_b), "m"},
                     {"l_a", fmt_g(g.l_a), "m"},
                     {"l_b", fmt_g(g.l_b), "m"},
                     {"theta_deg", arr(g.theta_deg), "deg"},
                     {"l_TP", fmt_g(g.l_TP), "m"},
                     {"l_TO", fmt_g(g.l_TO), "m"}});
  block("inertia", {{"m_P", fmt_g(m.m_P), "kg, without payload"},
                    {"payload", fmt_g(m.payload), "kg"},
                    {"m_BC", fmt_g(m.m_BC), "kg"},
                    {"Theta_BC", fmt_g(m.Theta_BC), "kg m^2"},
                    {"m_T", fmt_g(m.m_T), "kg"},
                    {"Theta_T", fmt_g(m.Theta_T), "kg m^2"},
                    {"Theta_Tphi", fmt_g(m.Theta_Tphi), "kg m^2"},
                    {"m_AB", fmt_g(m.m_AB), "kg"},
                    {"l_AB", fmt_g(m.l_AB), "m"},
                    {"Theta_motor", fmt_g(m.Theta_motor), "kg m^2"}});
  block("friction", {{"viscous", arr(f.viscous), "N m s/rad"},
                     {"coulomb", arr(f.coulomb), "N m"},
                     {"smoothing", fmt_g(f.smoothing), "rad/s"}});
  out.push_back("  gravity: " + fmt_g(P.raw.gravity) + "  # [m/s^2]");
  for (std::size_t i = end; i < lines.size(); ++i) out.push_back(lines[i]);
  std::string s;
  for (const std::string& l : out) s += l + "\n";
  return s;
}

}  // namespace delta::ident
