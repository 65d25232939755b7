// delta-ident's pieces: the zero-phase filter, the constrained least squares, the
// excitation (rest to rest at home, inside the limits, better conditioned than where the
// optimiser started), the telemetry checks, the configuration rewrite, and the fit on
// telemetry synthesised from a known robot (recovered to the quantisation's error), plus
// the program's refusals (exit status 1, no file written).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "delta/config/robot.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/config/yaml.hpp"
#include "delta/model/dynamics.hpp"
#include "excite.hpp"
#include "fit.hpp"

namespace dm = delta::model;
namespace id = delta::ident;
using dm::Vec3;
using dm::Vec4;

namespace {

std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

dm::Params robot(double scale_mass, const std::array<double, 4>& b, const std::array<double, 4>& c) {
  dm::RawParams raw;
  raw.shaft = dm::ShaftModel::Rigid;
  dm::Inertia& in = raw.inertia;
  in.m_P *= scale_mass;
  in.m_BC *= 1.2;
  in.m_T *= 0.8;
  in.Theta_T *= 1.25;
  in.Theta_Tphi *= 1.3;
  in.m_AB *= 0.85;
  in.Theta_motor = 0.004;
  raw.friction.viscous = b;
  raw.friction.coulomb = c;
  dm::Params P;
  dm::ParamError e;
  EXPECT_TRUE(dm::make_params(raw, P, e)) << e.reason;
  return P;
}

/// Telemetry of robot `truth` following `traj` exactly, as the node writes it: q counts
/// of the bench drives (gear 10, 131072 counts per motor revolution), speeds to 1 count/s,
/// torques to the 0x6077 resolution (6 N m rated, gear 10: 0.06 N m at the joint).
/// delay_samples > 0: each row's torque is that of the sample delay_samples earlier (a
/// drive reporting its torque late; the first rows repeat the first torque).
void write_telemetry(const std::string& path, const dm::Params& truth, const std::vector<dm::CartesianSample>& traj,
                     double payload = 0.0, bool quantise = true, int delay_samples = 0) {
  std::ofstream f(path);
  f << "cycle,t_s,state,x,y,z,q1,q2,q3,q4,qd1,qd2,qd3,qd4,tau1,tau2,tau3,tau4,payload_est\n";
  const double rad_per_count = 2.0 * std::numbers::pi / (10.0 * 131072.0);
  auto qz = [&](double v, double step) { return quantise ? std::round(v / step) * step : v; };
  char line[1024];
  std::uint64_t cycle = 0;
  std::vector<dm::KinData> kin(traj.size());
  std::vector<Vec4> torques(traj.size());
  for (std::size_t k = 0; k < traj.size(); ++k) {
    const auto& s = traj[k];
    EXPECT_TRUE(dm::inverse_kinematics(truth, s.p, kin[k]).ok());
    EXPECT_TRUE(dm::differential_kinematics(truth, s.pd, s.pdd, kin[k]).ok());
    EXPECT_TRUE(dm::inverse_dynamics(truth, dm::mass_model(truth, dm::Reduction::Full, payload, s.p), kin[k], s.phid,
                                     s.phidd, torques[k]).ok());
  }
  for (std::size_t k = 0; k < traj.size(); ++k) {
    const auto& s = traj[k];
    const dm::KinData& kd = kin[k];
    Vec4 tau = torques[k >= static_cast<std::size_t>(delay_samples) ? k - static_cast<std::size_t>(delay_samples) : 0];
    Vec4 q, qd;
    q << kd.q, s.phi;
    qd << kd.qd, s.phid;
    for (int j = 0; j < 4; ++j) {
      q[j] = qz(q[j], rad_per_count);
      qd[j] = qz(qd[j], rad_per_count);
      tau[j] = qz(tau[j], 0.06);
    }
    Vec3 p;
    EXPECT_TRUE(dm::forward_kinematics(truth, q.head<3>(), p).ok());
    std::snprintf(line, sizeof line,
                  "%llu,%.17g,3,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,nan\n",
                  static_cast<unsigned long long>(cycle++), s.t, p.x(), p.y(), p.z(), q[0], q[1], q[2], q[3], qd[0], qd[1],
                  qd[2], qd[3], tau[0], tau[1], tau[2], tau[3]);
    f << line;
  }
}

/// The robot the fit tests identify: off the defaults, with friction on every joint.
dm::Params known_truth() { return robot(1.3, {0.3, 0.25, 0.35, 0.002}, {1.0, 1.2, 0.8, 0.02}); }

/// The defaults with the rigid shaft: the fit tests' nominal configuration.
dm::Params rigid_nominal() {
  dm::RawParams raw;
  raw.shaft = dm::ShaftModel::Rigid;
  dm::Params P;
  dm::ParamError e;
  EXPECT_TRUE(dm::make_params(raw, P, e)) << e.reason;
  return P;
}

id::ExciteSpec quick_spec() {
  id::ExciteSpec s;
  s.period = 1.0;
  s.harmonics = 6;
  s.duration = 6.0;
  s.sample = 2e-3;
  s.evaluations = 60;
  s.seed = 3;
  return s;
}

}  // namespace

TEST(IdentFilter, ZeroPhaseAndLowPass) {
  const double rate = 1000.0;
  std::vector<double> slow(4000), fast(4000), dc(4000, 3.25);
  for (std::size_t k = 0; k < slow.size(); ++k) {
    const double t = static_cast<double>(k) / rate;
    slow[k] = std::sin(2.0 * std::numbers::pi * 2.0 * t);
    fast[k] = std::sin(2.0 * std::numbers::pi * 200.0 * t);
  }
  const auto ys = id::zero_phase_lowpass(slow, 20.0, rate);
  const auto yf = id::zero_phase_lowpass(fast, 20.0, rate);
  const auto yd = id::zero_phase_lowpass(dc, 20.0, rate);
  double e_slow = 0.0, a_fast = 0.0, e_dc = 0.0;
  for (std::size_t k = 500; k < 3500; ++k) {
    e_slow = std::max(e_slow, std::abs(ys[k] - slow[k]));  // no lag: the same sine
    a_fast = std::max(a_fast, std::abs(yf[k]));
  }
  for (double v : yd) e_dc = std::max(e_dc, std::abs(v - 3.25));
  EXPECT_LT(e_slow, 1e-4);  // |H(2 Hz)|^2 = 1 / (1 + (2/20)^4)^... : 1e-4, no phase
  EXPECT_LT(a_fast, 0.02);  // 200 Hz: 10x the cut-off, two passes of 40 dB/decade
  EXPECT_LT(e_dc, 1e-12);
}

TEST(IdentNnls, MatchesTheUnconstrainedSolutionOrHoldsAtZero) {
  Eigen::MatrixXd A(3, 3);
  A << 4, 1, 0.5, 1, 3, 0.2, 0.5, 0.2, 2;
  const Eigen::Vector3d inside(0.5, 1.0, 2.0);
  EXPECT_LT((id::nnls_normal(A, A * inside) - inside).norm(), 1e-12);
  // The unconstrained optimum has x1 < 0: NNLS holds it at 0 and is optimal for the rest
  // (KKT: gradient zero on the free ones, pointing outward on the bound one).
  const Eigen::Vector3d c = A * Eigen::Vector3d(0.5, -1.0, 2.0);
  const Eigen::VectorXd x = id::nnls_normal(A, c);
  EXPECT_EQ(x[1], 0.0);
  const Eigen::VectorXd g = A * x - c;
  EXPECT_NEAR(g[0], 0.0, 1e-12);
  EXPECT_NEAR(g[2], 0.0, 1e-12);
  EXPECT_GT(g[1], 0.0);
}

TEST(IdentExcite, RestToRestInsideTheLimitsAndBetterConditioned) {
  const dm::Params P = robot(1.0, {}, {});
  id::ExciteLimits L;
  const id::ExciteSpec spec = quick_spec();
  const id::ExciteResult r = id::optimise_excitation(P, dm::Reduction::Full, L, spec);
  EXPECT_LT(r.condition, r.initial_condition);
  EXPECT_LT(r.condition, id::kMaxCondition);
  EXPECT_LE(r.use.use, spec.usage);
  EXPECT_GT(r.use.use, 0.9 * spec.usage);  // scaled up to the limit it meets
  const auto v = id::excitation_samples(spec, r.trajectory);
  ASSERT_EQ(v.size(), 3001u);
  for (const auto* s : {&v.front(), &v.back()}) {
    EXPECT_LT((s->p - spec.home).norm(), 1e-15);
    EXPECT_EQ(s->pd.norm() + s->pdd.norm() + std::abs(s->phid) + std::abs(s->phidd), 0.0);
  }
  // the series itself is at rest at home at the period ends (not only the clamped ends)
  const dm::CartesianSample mid = r.trajectory.at(spec.period);
  EXPECT_LT((mid.p - spec.home).norm(), 1e-12);
  EXPECT_LT(mid.pd.norm(), 1e-11);
  EXPECT_LT(mid.pdd.norm(), 1e-9);
  // exact derivatives (central differences of the series)
  const double h = 1e-5, t = 0.731;
  const auto a = r.trajectory.at(t - h), b = r.trajectory.at(t + h), s = r.trajectory.at(t);
  EXPECT_LT(((b.p - a.p) / (2 * h) - s.pd).norm(), 1e-6 * std::max(1.0, s.pd.norm()));
  EXPECT_LT(((b.pd - a.pd) / (2 * h) - s.pdd).norm(), 1e-5 * std::max(1.0, s.pdd.norm()));
  EXPECT_GT(std::abs(s.phid) + std::abs(r.trajectory.at(0.3).phid), 0.0);  // the fourth axis moves
  // tighter limits, smaller motion
  id::ExciteLimits tight = L;
  tight.tau_max = Vec4(20.0, 20.0, 20.0, 1.0);
  const id::ExciteResult rt = id::optimise_excitation(P, dm::Reduction::Full, tight, spec);
  EXPECT_LE(id::limit_use(P, tight, rt.trajectory, {0.1, 0.5, 0.9}).use, spec.usage);
}

// The fit on synthetic telemetry of a known robot (rigid shaft, friction): exact data give
// every base parameter to 0.1 % (what is left: the filters and the five-point derivative);
// quantised as the bench's drives quantise (encoder counts, 0x6077 in 0.06 N m steps) to a
// few per cent (the torque's quantisation error is not white: at a slow excitation like
// this one it biases the gravity-weighted parameters, m_T most), and the torque prediction
// stays within 1 % of the peak; the written configuration reads back as the identified
// robot.
TEST(IdentFit, RecoversTheBaseParametersOfAKnownRobot) {
  const std::string dir = ::testing::TempDir();
  const dm::Params truth = known_truth();
  const dm::Params nominal = rigid_nominal();
  const id::ExciteSpec spec = quick_spec();
  const id::ExciteResult ex = id::optimise_excitation(nominal, dm::Reduction::Full, id::ExciteLimits{}, spec);
  id::FitOptions o;
  auto identify = [&](bool quantise, double tol) {
    const std::string tel = dir + (quantise ? "ident-synth.csv" : "ident-synth-exact.csv");
    write_telemetry(tel, truth, id::excitation_samples(spec, ex.trajectory), 0.0, quantise);
    const std::vector<id::Telemetry> runs{id::read_telemetry(tel, nominal)};
    EXPECT_NEAR(runs[0].period, 2e-3, 1e-12);
    const id::Prepared d = id::prepare(nominal, dm::Reduction::Full, runs, o);
    const id::FitResult r = id::fit(nominal, dm::Reduction::Full, d, o);
    const Eigen::VectorXd want = dm::base_values(r.base, dm::parameter_vector(truth, 0.0));
    EXPECT_EQ(r.value.size(), want.size());
    for (int i = 0; i < r.base.count && i < want.size(); ++i) {
      EXPECT_NEAR(r.value[i], want[i], tol * std::abs(want[i])) << dm::base_name(r.base, i) << (quantise ? " quantised" : "");
      EXPECT_GT(r.se[i], 0.0);
    }
    EXPECT_TRUE(r.fourth_axis);
    EXPECT_LT(r.condition, id::kMaxCondition);
    // identified vs measured on the data: the torque prediction within 1 % of the peak
    EXPECT_LT(id::predict(r.identified, dm::Reduction::Full, runs, o).e_max, 1e-2);
    return r;
  };
  identify(false, 1e-3);
  const id::FitResult r = identify(true, 5e-2);
  // the configuration text round trip
  const std::string yaml = slurp(DELTA_CONFIG_YAML);
  const std::string out = id::with_robot_section(yaml, r.identified, {"identified for a test"});
  const delta::config::RobotConfig back = delta::config::read_robot_config(delta::config::parse_string(out, "out.yaml"));
  EXPECT_LT((dm::parameter_vector(back.params, 0.0) - dm::parameter_vector(r.identified, 0.0)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_NE(out.find("  # identified for a test\n"), std::string::npos);
  // everything after the robot section is the input's, line for line
  const auto after_in = yaml.substr(yaml.find("\nmodel:"));
  const auto after_out = out.substr(out.find("\nmodel:"));
  EXPECT_EQ(after_in, after_out);
}

// A torque reported one sample (2 ms) late: the fit finds the offset and the parameters
// as if it were not there; told there is none, the friction comes out biased.
TEST(IdentFit, FindsTheTorquesTimeOffset) {
  const std::string dir = ::testing::TempDir();
  const dm::Params truth = known_truth();
  const dm::Params nominal = rigid_nominal();
  const id::ExciteSpec spec = quick_spec();
  const id::ExciteResult ex = id::optimise_excitation(nominal, dm::Reduction::Full, id::ExciteLimits{}, spec);
  const std::string tel = dir + "ident-synth-late.csv";
  write_telemetry(tel, truth, id::excitation_samples(spec, ex.trajectory), 0.0, false, 1);
  const std::vector<id::Telemetry> runs{id::read_telemetry(tel, nominal)};
  id::FitOptions o;
  const id::Prepared d = id::prepare(nominal, dm::Reduction::Full, runs, o);
  // the shifted torque: at a whole sample its neighbour (to the rounding of the period)
  const Eigen::VectorXd one_late = d.tau_at(2e-3);
  EXPECT_LT((one_late.segment(40, 4) - d.tau_near.col(id::kMaxDelayPeriods + 1).segment(40, 4)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(d.tau_at(0.0) == d.tau);
  EXPECT_THROW((void)d.tau_at(4.1e-3), id::IdentError);
  const Eigen::VectorXd want = dm::base_values(dm::base_parameters(nominal, dm::Reduction::Full),
                                               dm::parameter_vector(truth, 0.0));
  const id::FitResult r = id::fit(nominal, dm::Reduction::Full, d, o);
  EXPECT_TRUE(r.delay_estimated);
  EXPECT_NEAR(r.torque_delay, 2e-3, 2e-5);
  EXPECT_NEAR(r.delay_bound, 4e-3, 1e-12);
  for (int i = 0; i < r.base.count; ++i)
    EXPECT_NEAR(r.value[i], want[i], 2e-3 * std::abs(want[i])) << dm::base_name(r.base, i);
  EXPECT_LT(r.sigma.head<3>().maxCoeff(), 0.1 * r.sigma_no_delay.head<3>().maxCoeff());
  // the offset given: the same fit
  o.estimate_delay = false;
  o.torque_delay = r.torque_delay;
  const id::FitResult given = id::fit(nominal, dm::Reduction::Full, d, o);
  EXPECT_FALSE(given.delay_estimated);
  EXPECT_LT((given.value - r.value).cwiseAbs().maxCoeff(), 1e-9 * r.value.cwiseAbs().maxCoeff());
  // told there is no offset: the viscous friction (the term in phase with the speed) is off
  o.torque_delay = 0.0;
  const id::FitResult none = id::fit(nominal, dm::Reduction::Full, d, o);
  double worst = 0.0;
  for (int i = 0; i < none.base.count; ++i)
    if (dm::base_name(none.base, i).rfind("b_", 0) == 0) worst = std::max(worst, std::abs(none.value[i] / want[i] - 1.0));
  EXPECT_GT(worst, 0.05);
}

TEST(IdentTelemetry, RefusesMissingColumnsNanAnotherRobotAndGaps) {
  const std::string dir = ::testing::TempDir();
  const dm::Params P = robot(1.0, {}, {});
  const id::ExciteSpec spec = quick_spec();
  id::FourierTrajectory f(spec, Eigen::VectorXd::Constant(8 * spec.harmonics + 1, 0.01), 1.0);
  auto traj = id::excitation_samples(spec, f);
  traj.resize(400);
  const std::string good = dir + "ident-good.csv";
  write_telemetry(good, P, traj);
  EXPECT_NO_THROW(id::read_telemetry(good, P));
  auto refused = [&](const std::string& text, const std::string& needle) {
    const std::string p = dir + "ident-bad.csv";
    std::ofstream(p) << text;
    try {
      id::read_telemetry(p, P);
    } catch (const id::IdentError& e) {
      return std::string(e.what()).find(needle) != std::string::npos ? ::testing::AssertionSuccess()
                                                                      : ::testing::AssertionFailure() << e.what();
    }
    return ::testing::AssertionFailure() << "not refused";
  };
  std::string text = slurp(good);
  // a column missing
  std::string no_tau3 = text;
  no_tau3.replace(no_tau3.find(",tau3"), 5, ",tau9");
  EXPECT_TRUE(refused(no_tau3, "missing column(s) tau3"));
  // NaN in a measured value (line 5: the 4th row)
  std::string nan = text;
  std::size_t at = 0;
  for (int l = 0; l < 4; ++l) at = nan.find('\n', at) + 1;
  const std::size_t c = nan.find(',', nan.find(',', nan.find(',', nan.find(',', nan.find(',', nan.find(',', at) + 1) + 1) + 1) + 1) + 1);
  nan.replace(c + 1, nan.find(',', c + 1) - c - 1, "nan");
  EXPECT_TRUE(refused(nan, ":5: q1: not finite"));
  // another robot: the same telemetry read with a longer crank
  dm::RawParams other = P.raw;
  other.geometry.l_a = 0.36;
  dm::Params Q;
  dm::ParamError e;
  ASSERT_TRUE(dm::make_params(other, Q, e));
  try {
    id::read_telemetry(good, Q);
    ADD_FAILURE() << "not refused";
  } catch (const id::IdentError& x) {
    EXPECT_NE(std::string(x.what()).find("telemetry of another robot"), std::string::npos) << x.what();
  }
  // a gap in the rows (decimated telemetry)
  std::string gap = text;
  const std::size_t l3 = gap.find('\n', gap.find('\n', gap.find('\n') + 1) + 1) + 1;
  gap.erase(l3, gap.find('\n', l3) + 1 - l3);
  EXPECT_TRUE(refused(gap, "t_s: step"));
}

// The program: too little excitation (a slow vertical move) and a wrong robot are refused
// with exit status 1, and no output file appears; a good run writes it.
TEST(IdentProgram, RefusalsWriteNothing) {
  const std::string dir = ::testing::TempDir();
  const std::string cfg = DELTA_CLOSEDLOOP_YAML;
  const dm::Params P = delta::config::load_robot_config(cfg).params;
  std::vector<dm::CartesianSample> slow;
  for (int k = 0; k <= 1500; ++k) {
    dm::CartesianSample s;
    s.t = 0.004 * k;
    s.p = Vec3(0.0, 0.0, -0.7556 - 0.05 * std::sin(0.5 * s.t));
    s.pd = Vec3(0.0, 0.0, -0.025 * std::cos(0.5 * s.t));
    s.pdd = Vec3(0.0, 0.0, 0.0125 * std::sin(0.5 * s.t));
    slow.push_back(s);
  }
  const std::string tel = dir + "ident-slow.csv";
  write_telemetry(tel, P, slow);
  const std::string out = dir + "ident-out.yaml";
  std::filesystem::remove(out);
  const std::string cmd = std::string(DELTA_IDENT) + " fit --config " + cfg + " --telemetry " + tel + " --out " + out +
                          " >" + dir + "ident.out 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 1);
  EXPECT_NE(slurp(dir + "ident.out").find("too little excitation: condition number"), std::string::npos)
      << slurp(dir + "ident.out");
  EXPECT_FALSE(std::filesystem::exists(out));
  // an excitation: accepted and written
  const std::string ex = dir + "ident-excite.csv";
  ASSERT_EQ(std::system((std::string(DELTA_IDENT) + " excite --config " + cfg + " --out " + ex +
                         " --duration 8 --evaluations 40 >" + dir + "ident-ex.out 2>&1").c_str()), 0)
      << slurp(dir + "ident-ex.out");
  EXPECT_NE(slurp(dir + "ident-ex.out").find("condition number of the base regressor"), std::string::npos);
  const delta::config::TrajectoryFile tf = delta::config::read_trajectory_csv(ex);
  const std::string tel2 = dir + "ident-excited.csv";
  write_telemetry(tel2, P, tf.samples);
  ASSERT_EQ(std::system((std::string(DELTA_IDENT) + " fit --config " + cfg + " --telemetry " + tel2 + " --out " + out +
                         " --report " + dir + "ident-report --validate " + tel2 + " >" + dir + "ident.out 2>&1").c_str()), 0)
      << slurp(dir + "ident.out");
  EXPECT_TRUE(std::filesystem::exists(out));
  EXPECT_TRUE(std::filesystem::exists(dir + "ident-report/report.md"));
  EXPECT_TRUE(std::filesystem::exists(dir + "ident-report/fit_tau1.svg"));
  EXPECT_NO_THROW(delta::config::load_robot_config(out));
  // another robot's telemetry: refused, and the earlier output stays as it was
  const std::string before = slurp(out);
  std::string longer = slurp(cfg);
  longer.replace(longer.find("l_a: 0.350"), 10, "l_a: 0.360");
  const std::string cfg2 = dir + "ident-other.yaml";
  std::ofstream(cfg2) << longer;
  const int rc2 = std::system((std::string(DELTA_IDENT) + " fit --config " + cfg2 + " --telemetry " + tel2 + " --out " + out +
                               " >" + dir + "ident.out 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(rc2), 1);
  EXPECT_NE(slurp(dir + "ident.out").find("telemetry of another robot"), std::string::npos) << slurp(dir + "ident.out");
  EXPECT_EQ(slurp(out), before);
}
