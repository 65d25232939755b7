// delta-ident: the robot's own parameters from its telemetry.
//
//   delta-ident excite --config ROBOT.yaml --out EXCITE.csv [--duration S] [--period S] [--seed N]
//                      [--harmonics H] [--evaluations N] [--usage F] [--home X,Y,Z]
//       an excitation trajectory (pose-input CSV at the configuration's control period,
//       from rest at home back to rest at home, inside every limit of the configuration),
//       optimised for the condition number of the base regressor, which it prints
//   delta-ident fit --config ROBOT.yaml --telemetry TEL.csv [--telemetry TEL2.csv ...]
//                   --out IDENTIFIED.yaml [--report DIR] [--validate TEL.csv ...]
//                   [--cutoff HZ] [--payload KG] [--max-condition C] [--torque-delay auto|MS]
//       the base parameters from the node's telemetry (fit.hpp), each with its standard
//       error, the torque residual, the torque's time offset against the states
//       (estimated, or given in ms); writes the configuration with the identified
//       robot.inertia and robot.friction; --report DIR: plots (SVG) and a markdown table;
//       --validate: the torque prediction on held-out runs, identified beside nominal;
//       --truth TRUE.yaml (simulation, where the truth is known): the true base parameters
//       and the true model's torques beside them
//   delta-ident draw --config ROBOT.yaml --out TRUE.yaml [--seed N] [--spread LO,HI] [--friction F]
//       a robot that is not the configuration: every inertial parameter off by LO..HI
//       (default 15..30 %, random sign; the crank's m_AB l_AB and Theta_AB too, the latter
//       by reflected motor inertia where it has to grow),
//       joint friction of about F (default 2 %) of the peak crank torque on the report's
//       trajectory; the rest of the file as it was (a simulated robot for --plant-config)
//
// Exit status: 0 done, 1 refused (too little excitation, missing columns, another robot,
// NaN, ...: a message on stderr, no file written), 2 bad arguments.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "delta/config/atomic_file.hpp"
#include "delta/config/robot.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/model/dynamics.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/node/config.hpp"
#include "excite.hpp"
#include "fit.hpp"
#include "svg.hpp"

namespace {

using namespace delta;
namespace id = delta::ident;

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw id::IdentError(path + ": cannot open");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_atomic(const std::string& path, const std::string& text) {
  config::AtomicFile f;
  if (!f.open(path)) throw id::IdentError(path + ": cannot write: " + std::strerror(errno));
  std::fputs(text.c_str(), f.stream());
  if (!f.commit()) throw id::IdentError(path + ": cannot write: " + std::strerror(errno));
}

std::string today() {
  const std::time_t now = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%d", std::gmtime(&now));
  return b;
}

// ---------------------------------------------------------------- excite

struct ExciteArgs {
  std::string config, out, home;
  id::ExciteSpec spec;
};

int cmd_excite(ExciteArgs a) {
  node::NodeConfig cfg;
  try {
    cfg = node::load_node_config(a.config);
  } catch (const config::ConfigError& e) {
    throw id::IdentError(e.what());
  }
  if (!a.home.empty()) {
    const auto v = config::split_fields(a.home, ',');
    if (v.size() != 3) throw id::IdentError("--home: expected X,Y,Z [m]");
    for (int i = 0; i < 3; ++i) a.spec.home[i] = std::stod(v[static_cast<std::size_t>(i)]);
  }
  a.spec.sample = cfg.control.period;
  id::ExciteLimits L;
  const control::Limits& cl = cfg.control.limits;
  L.box_min = cl.workspace.box_min;
  L.box_max = cl.workspace.box_max;
  L.radius = cl.workspace.radius;
  L.phi_min = cl.workspace.phi_min;
  L.phi_max = cl.workspace.phi_max;
  L.q_min = cl.joint.q_min;
  L.q_max = cl.joint.q_max;
  L.qd_max = cl.joint.qd_max;
  L.tau_max = cl.joint.tau_max;
  L.v_max = cfg.control.monitor.v_max;
  L.a_max = cfg.control.monitor.a_max;
  L.phid_max = cfg.control.monitor.phid_max;
  L.phidd_max = cfg.control.monitor.phidd_max;
  const model::Params& P = cfg.robot.params;
  std::fprintf(stderr, "delta-ident excite: %d harmonics of a %.6g s period, %d candidates (seed %u)\n",
               a.spec.harmonics, a.spec.period, a.spec.evaluations, a.spec.seed);
  const auto t0 = std::chrono::steady_clock::now();
  const id::ExciteResult r = id::optimise_excitation(P, cfg.robot.reduction, L, a.spec, [&](int n, double c) {
    std::fprintf(stderr, "  %d/%d candidates, best condition number %.4g\n", n, a.spec.evaluations, c);
  });
  const std::vector<model::CartesianSample> v = id::excitation_samples(a.spec, r.trajectory);
  if (!config::write_trajectory_csv(a.out, v, true)) throw id::IdentError(a.out + ": cannot write");
  double vmax = 0.0, amax = 0.0;
  for (const auto& s : v) {
    vmax = std::max(vmax, s.pd.norm());
    amax = std::max(amax, s.pdd.norm());
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s: %zu samples at %.6g s, %.6g s (%g periods of %.6g s), from rest at home (%.4g, %.4g, %.4g) m "
              "back to rest there\n",
              a.out.c_str(), v.size(), a.spec.sample, v.back().t, std::round(v.back().t / a.spec.period), a.spec.period,
              a.spec.home.x(), a.spec.home.y(), a.spec.home.z());
  std::printf("condition number of the base regressor: %.4g (first candidate %.4g; fit refuses above %g)\n", r.condition,
              r.initial_condition, id::kMaxCondition);
  std::printf("tightest limit: %s at %.0f %% (allowed %.0f %%); peak speed %.3g m/s, acceleration %.3g m/s^2; %.1f s\n",
              r.use.which.c_str(), 100.0 * r.use.use, 100.0 * a.spec.usage, vmax, amax, secs);
  return 0;
}

// ---------------------------------------------------------------- fit

struct FitArgs {
  std::string config, out, report, truth;
  std::vector<std::string> telemetry, validate;
  id::FitOptions opt;
};

std::string pct(double v, double ref) {
  // a reference that is zero to rounding (no friction configured) has no relative error
  return std::abs(ref) > 1e-12 * std::max(1.0, std::abs(v)) ? fmt::format("{:+.2f} %", 100.0 * (v - ref) / std::abs(ref))
                                                           : std::string("-");
}

void plots(const std::string& dir, const std::string& tag, const id::Prediction& p, const std::string& what) {
  static const char* colors[2] = {"#1f77b4", "#d62728"};
  for (int j = 0; j < 4; ++j) {
    id::Series m{"measured (0x6077, filtered)", colors[0], p.t, {}}, q{"predicted", colors[1], p.t, {}};
    for (std::size_t k = 0; k < p.t.size(); ++k) {
      m.y.push_back(p.measured[k][j]);
      q.y.push_back(p.predicted[k][j]);
    }
    const std::string name = j < 3 ? fmt::format("crank {}", j + 1) : std::string("fourth axis");
    id::write_svg_plot(fmt::format("{}/{}_tau{}.svg", dir, tag, j + 1), fmt::format("{}: torque of {} ({})", tag, name, what),
                       "t [s]", "torque [N m]", {m, q});
  }
  std::vector<id::Series> res;
  static const char* c4[4] = {"#1f77b4", "#2ca02c", "#d62728", "#9467bd"};
  for (int j = 0; j < 4; ++j) {
    id::Series s{j < 3 ? fmt::format("crank {}", j + 1) : std::string("fourth axis"), c4[j], p.t, {}};
    for (std::size_t k = 0; k < p.t.size(); ++k) s.y.push_back(p.predicted[k][j] - p.measured[k][j]);
    res.push_back(std::move(s));
  }
  id::write_svg_plot(fmt::format("{}/{}_residual.svg", dir, tag), fmt::format("{}: predicted - measured torque ({})", tag, what),
                     "t [s]", "torque [N m]", res);
}

/// The robot and model sections of a configuration file, errors as IdentError.
config::RobotConfig load_robot(const std::string& path, const std::string& what = "") {
  try {
    return config::load_robot_config(path);
  } catch (const config::ConfigError& e) {
    throw id::IdentError(what + e.what());
  }
}

int cmd_fit(const FitArgs& a) {
  const config::RobotConfig rc = load_robot(a.config);
  const std::string yaml = read_text(a.config);
  const model::Params& P = rc.params;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<id::Telemetry> runs;
  for (const auto& f : a.telemetry) runs.push_back(id::read_telemetry(f, P));
  const id::Prepared data = id::prepare(P, rc.reduction, runs, a.opt);
  const id::FitResult r = id::fit(P, rc.reduction, data, a.opt);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<id::Telemetry> held;
  for (const auto& f : a.validate) held.push_back(id::read_telemetry(f, P));
  model::Params truth;
  Eigen::VectorXd true_base;
  if (!a.truth.empty()) {
    truth = load_robot(a.truth, "--truth: ").params;
    true_base = model::base_values(r.base, model::parameter_vector(truth, 0.0));
  }

  std::string names;
  for (const auto& f : a.telemetry) names += (names.empty() ? "" : ", ") + std::filesystem::path(f).filename().string();
  std::string table = fmt::format(
      "Fit of {} running samples from {} ({}), level {}, shaft {}, cutoff {:g} Hz: condition number {:.4g} (bound {:g}), "
      "{:.2f} s\n\n| base parameter | identified | std. error | configuration | identified vs configuration |{}\n"
      "|---|---|---|---|---|{}\n",
      r.samples, names, a.telemetry.size() == 1 ? "1 file" : fmt::format("{} files", a.telemetry.size()),
      static_cast<int>(rc.reduction), P.raw.shaft == model::ShaftModel::Rigid ? "rigid" : "equivalent", a.opt.cutoff,
      r.condition, a.opt.max_condition, secs, a.truth.empty() ? "" : " truth | identified vs truth |",
      a.truth.empty() ? "" : "---|---|");
  double worst_truth = 0.0;
  for (int i = 0; i < r.base.count; ++i) {
    const int k = r.base.kept[static_cast<std::size_t>(i)];
    const auto u = static_cast<std::size_t>(i);
    std::string se = !r.fitted[u] ? "not fitted" : fmt::format("{:.3g} ({:.2f} %)", r.se[i], r.value[i] != 0.0 ? 100.0 * r.se[i] / std::abs(r.value[i]) : 0.0);
    if (r.at_bound[u]) se += ", at the bound 0";
    table += fmt::format("| {} [{}] | {:.6g} | {} | {:.6g} | {} |", model::base_name(r.base, i), model::param_unit(k),
                         r.value[i], se, r.nominal[i], pct(r.value[i], r.nominal[i]));
    if (!a.truth.empty()) {
      table += fmt::format(" {:.6g} | {} |", true_base[i], pct(r.value[i], true_base[i]));
      if (r.fitted[u] && std::abs(true_base[i]) > 1e-12)
        worst_truth = std::max(worst_truth, std::abs(r.value[i] - true_base[i]) / std::abs(true_base[i]));
    }
    table += "\n";
  }
  if (!a.truth.empty())
    table += fmt::format("\nlargest error of a fitted base parameter against the truth: {:.3f} %\n", 100.0 * worst_truth);
  table += "\n| joint | residual RMS [N m] | measured RMS [N m] | residual / measured |\n|---|---|---|---|\n";
  for (int j = 0; j < (r.fourth_axis ? 4 : 3); ++j)
    table += fmt::format("| {} | {:.4g} | {:.4g} | {:.2f} % |\n", j < 3 ? fmt::format("crank {}", j + 1) : std::string("fourth axis"),
                         r.sigma[j], r.torque_rms[j], r.torque_rms[j] > 0 ? 100.0 * r.sigma[j] / r.torque_rms[j] : 0.0);
  if (r.delay_estimated)
    table += fmt::format("\ntorque time offset (estimated, within +-{:.3g} ms): {:.4f} ms (the torque that of the state that "
                         "long before); residual RMS at offset 0: {:.4g} / {:.4g} / {:.4g} N m (cranks)\n",
                         r.delay_bound * 1e3, r.torque_delay * 1e3, r.sigma_no_delay[0], r.sigma_no_delay[1],
                         r.sigma_no_delay[2]);
  else
    table += fmt::format("\ntorque time offset (given): {:.4f} ms\n", r.torque_delay * 1e3);
  for (const auto& n : r.notes) table += "\n- " + n;
  table += "\n";
  std::vector<id::Prediction> pv_id, pv_nom;
  if (!held.empty()) {
    table += "\nTorque prediction on held-out runs, E = sum_i |tau_i - tau_i,ref| / max |tau_ref| (cranks): against the "
             "measured torque (the robot itself)";
    table += a.truth.empty() ? ".\n" : " and against the true robot's model (--truth).\n";
    table += "\n| held-out run | E_max identified | E_max configuration | E_rms identified | E_rms configuration |";
    table += a.truth.empty() ? "" : " E_max identified vs true model | E_max configuration vs true model |";
    table += " peak |torque| [N m] |\n|---|---|---|---|---|";
    table += a.truth.empty() ? "" : "---|---|";
    table += "---|\n";
    for (const auto& h : held) {
      pv_id.push_back(id::predict(r.identified, rc.reduction, {h}, a.opt));
      pv_nom.push_back(id::predict(P, rc.reduction, {h}, a.opt));
      table += fmt::format("| {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |", std::filesystem::path(h.file).filename().string(),
                           pv_id.back().e_max, pv_nom.back().e_max, pv_id.back().e_rms, pv_nom.back().e_rms);
      if (!a.truth.empty()) {
        const id::Prediction pt = id::predict(truth, rc.reduction, {h}, a.opt);
        table += fmt::format(" {:.3e} | {:.3e} |", id::prediction_error(pv_id.back(), pt).e_max,
                             id::prediction_error(pv_nom.back(), pt).e_max);
      }
      table += fmt::format(" {:.4g} |\n", pv_id.back().peak);
    }
  }
  std::fputs(table.c_str(), stdout);

  // All checks passed: the outputs.
  std::vector<std::string> comment = {
      fmt::format("robot.inertia and robot.friction identified by delta-ident fit on {} from {}", today(), names),
      fmt::format("({} running samples, condition number {:.4g}, residual RMS cranks {:.3g} / {:.3g} / {:.3g} N m,", r.samples,
                  r.condition, r.sigma[0], r.sigma[1], r.sigma[2]),
      fmt::format("the telemetry's torque {:.4f} ms behind its states, {});", r.torque_delay * 1e3,
                  r.delay_estimated ? "estimated" : "given"),
      fmt::format("the rest of this file is {} as it was", std::filesystem::path(a.config).filename().string())};
  const std::string out = id::with_robot_section(yaml, r.identified, comment);
  // What was written must read back as what was identified.
  const config::RobotConfig back = config::read_robot_config(config::parse_string(out, a.out));
  const model::ParamVector th_back = model::parameter_vector(back.params, 0.0);
  const model::ParamVector th_id = model::parameter_vector(r.identified, 0.0);
  if ((th_back - th_id).cwiseAbs().maxCoeff() > 1e-12 * th_id.cwiseAbs().maxCoeff())
    throw id::IdentError("internal: the written configuration does not read back as identified");
  if (!a.report.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.report, ec);
    if (ec) throw id::IdentError(a.report + ": cannot create: " + ec.message());
    plots(a.report, "fit", id::predict(r.identified, rc.reduction, runs, a.opt), "identification data, identified parameters");
    std::string md = "# Identification\n\n" + table + "\n![crank 1](fit_tau1.svg)\n![crank 2](fit_tau2.svg)\n"
                     "![crank 3](fit_tau3.svg)\n![fourth axis](fit_tau4.svg)\n![residual](fit_residual.svg)\n";
    for (std::size_t h = 0; h < held.size(); ++h) {
      const std::string tag = fmt::format("validate{}", h + 1);
      plots(a.report, tag, pv_id[h], std::filesystem::path(held[h].file).filename().string() + ", identified parameters");
      md += fmt::format("\n![{0} crank 1]({0}_tau1.svg)\n![{0} residual]({0}_residual.svg)\n", tag);
    }
    write_atomic(a.report + "/report.md", md);
  }
  write_atomic(a.out, out);
  std::printf("wrote %s%s\n", a.out.c_str(), a.report.empty() ? "" : (" and " + a.report + "/report.md").c_str());
  return 0;
}

// ---------------------------------------------------------------- draw

struct DrawArgs {
  std::string config, out, spread = "0.15,0.30";
  unsigned seed = 1;
  double friction = 0.02;
};

int cmd_draw(const DrawArgs& a) {
  const config::RobotConfig rc = load_robot(a.config);
  const auto sp = config::split_fields(a.spread, ',');
  if (sp.size() != 2) throw id::IdentError("--spread: expected LO,HI (e.g. 0.15,0.30)");
  const double lo = std::stod(sp[0]), hi = std::stod(sp[1]);
  if (!(lo >= 0.0 && hi >= lo && hi < 0.9)) throw id::IdentError("--spread: 0 <= LO <= HI < 0.9");
  const model::Params& P = rc.params;
  // Peak crank torque of the nominal robot on the report's trajectory (friction scale).
  double peak = 0.0;
  for (int k = 0; k <= 2000; ++k) {
    const model::CartesianSample s = model::test_trajectory(0.005 * k);
    model::KinData kd;
    model::Vec4 tau;
    if (model::inverse_kinematics(P, s.p, kd).ok() && model::differential_kinematics(P, s.pd, s.pdd, kd).ok() &&
        model::inverse_dynamics(P, model::mass_model(P, rc.reduction, 0.0, s.p), kd, 0.0, 0.0, tau).ok())
      peak = std::max(peak, tau.head<3>().cwiseAbs().maxCoeff());
  }
  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> mag(lo, hi), unit(0.0, 1.0);
  auto off = [&](double v) { return v * (1.0 + (unit(rng) < 0.5 ? -1.0 : 1.0) * mag(rng)); };
  model::Params out;
  for (int tries = 0;; ++tries) {
    if (tries > 100) throw id::IdentError("draw: no consistent robot in 100 draws (4 Theta_BC / l_b^2 <= m_BC)");
    model::RawParams raw = P.raw;
    model::Inertia& in = raw.inertia;
    in.m_P = off(in.m_P);
    in.m_BC = off(in.m_BC);
    in.Theta_BC = off(in.Theta_BC);
    in.m_T = off(in.m_T);
    in.Theta_T = off(in.Theta_T);
    in.Theta_Tphi = off(in.Theta_Tphi);
    // The crank as the model has it: its first moment m_AB l_AB and its inertia Theta_AB
    // (m_AB l_AB^2 + the reflected motor inertia nobody measured) each 15..30 % off, l_AB too.
    const double first = off(P.raw.inertia.m_AB * P.raw.inertia.l_AB);
    in.l_AB = off(in.l_AB);
    in.m_AB = first / in.l_AB;
    double theta_ab = off(P.Theta_AB);
    if (theta_ab < first * in.l_AB) theta_ab = P.Theta_AB * (1.0 + mag(rng));  // a motor adds inertia
    in.Theta_motor = theta_ab - first * in.l_AB;
    for (std::size_t j = 0; j < 3; ++j) {
      raw.friction.coulomb[j] = a.friction * peak * (0.75 + 0.5 * unit(rng));
      raw.friction.viscous[j] = 0.1 * a.friction * peak * (0.75 + 0.5 * unit(rng));  // [N m s/rad]: as much at 10 rad/s
    }
    raw.friction.coulomb[3] = 0.02 * (0.75 + 0.5 * unit(rng));
    raw.friction.viscous[3] = 0.002 * (0.75 + 0.5 * unit(rng));
    model::ParamError err;
    if (model::make_params(raw, out, err)) break;
  }
  const model::ParamVector t0 = model::parameter_vector(P, 0.0), t1 = model::parameter_vector(out, 0.0);
  std::printf("robot drawn with seed %u (peak crank torque of the configuration on the report's trajectory %.4g N m):\n",
              a.seed, peak);
  for (int k = 0; k < model::kParamCount; ++k)
    std::printf("  %-12s %12.6g -> %12.6g %s (%s)\n", model::param_name(k), t0[k], t1[k], model::param_unit(k),
                pct(t1[k], t0[k]).c_str());
  const std::string text = id::with_robot_section(
      read_text(a.config), out,
      {fmt::format("a robot drawn by delta-ident draw --seed {} --spread {} --friction {} from {}", a.seed, a.spread,
                   a.friction, std::filesystem::path(a.config).filename().string())});
  write_atomic(a.out, text);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"delta-ident: the robot's own parameters from its telemetry"};
  app.require_subcommand(1);
  ExciteArgs ex;
  auto* ce = app.add_subcommand("excite", "write an excitation trajectory optimised for identification");
  ce->add_option("--config", ex.config, "the robot's configuration (its limits and control period)")->required();
  ce->add_option("--out", ex.out, "trajectory CSV to write")->required();
  ce->add_option("--duration", ex.spec.duration, "[s], rounded up to whole periods")->capture_default_str()->check(CLI::PositiveNumber);
  ce->add_option("--period", ex.spec.period, "base period of the Fourier series [s]")->capture_default_str()->check(CLI::PositiveNumber);
  ce->add_option("--seed", ex.spec.seed, "seed of the optimiser")->capture_default_str();
  ce->add_option("--harmonics", ex.spec.harmonics, "harmonics per axis")->capture_default_str()->check(CLI::Range(2, 20));
  ce->add_option("--evaluations", ex.spec.evaluations, "candidates the optimiser tries")->capture_default_str()->check(CLI::Range(1, 100000));
  ce->add_option("--usage", ex.spec.usage, "fraction of each limit the trajectory may use")->capture_default_str()->check(CLI::Range(0.01, 1.0));
  ce->add_option("--home", ex.home, "home pose X,Y,Z [m] (default 0,0,-0.7556)");
  FitArgs fa;
  auto* cf = app.add_subcommand("fit", "identify the robot's parameters from telemetry");
  cf->add_option("--config", fa.config, "the robot's configuration (nominal parameters, reduction, shaft model)")->required();
  cf->add_option("--telemetry", fa.telemetry, "the node's telemetry CSV of an identification run (repeatable)")->required();
  cf->add_option("--out", fa.out, "the configuration with the identified robot.inertia and robot.friction")->required();
  cf->add_option("--report", fa.report, "directory for plots (SVG) and a markdown table");
  cf->add_option("--validate", fa.validate, "telemetry of a held-out run to predict (repeatable)");
  cf->add_option("--cutoff", fa.opt.cutoff, "zero-phase low-pass cut-off [Hz]")->capture_default_str()->check(CLI::PositiveNumber);
  cf->add_option_function<std::string>(
        "--torque-delay",
        [&fa](const std::string& v) {
          if (v == "auto") {
            fa.opt.estimate_delay = true;
            return;
          }
          std::size_t used = 0;
          double ms = 0.0;
          try {
            ms = std::stod(v, &used);
          } catch (const std::exception&) {
            used = 0;
          }
          if (used != v.size() || !std::isfinite(ms)) throw CLI::ValidationError("--torque-delay", "auto or a time in ms, not '" + v + "'");
          fa.opt.estimate_delay = false;
          fa.opt.torque_delay = ms * 1e-3;
        },
        "the torque's time offset against the states [ms] (> 0: reported late), or auto: estimated (default)")
      ->default_str("auto");
  cf->add_option("--payload", fa.opt.payload, "payload on the platform during the runs [kg]")->capture_default_str()->check(CLI::NonNegativeNumber);
  cf->add_option("--max-condition", fa.opt.max_condition, "refuse data whose base regressor has a larger condition number")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cf->add_option("--truth", fa.truth, "the true robot (simulation): its base parameters and torques beside the identified");
  DrawArgs da;
  auto* cd = app.add_subcommand("draw", "write a robot whose parameters are off the configuration's (for simulation)");
  cd->add_option("--config", da.config, "the nominal configuration")->required();
  cd->add_option("--out", da.out, "the configuration of the drawn robot")->required();
  cd->add_option("--seed", da.seed, "seed of the draw")->capture_default_str();
  cd->add_option("--spread", da.spread, "LO,HI: relative deviation of each inertial parameter")->capture_default_str();
  cd->add_option("--friction", da.friction, "joint friction as a fraction of the peak crank torque")->capture_default_str()
      ->check(CLI::Range(0.0, 0.5));
  CLI11_PARSE(app, argc, argv);
  try {
    if (ce->parsed()) return cmd_excite(ex);
    if (cf->parsed()) return cmd_fit(fa);
    if (cd->parsed()) return cmd_draw(da);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "delta-ident: %s\n", e.what());
    return 1;
  }
  return 2;
}
