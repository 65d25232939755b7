// delta-validate --config FILE.yaml --out DIR [--rate HZ] [--payload KG] [--misparam KG]
//
// The report's validation (Sec. 4) with MuJoCo as the multibody model, along the test
// trajectory (50)-(52), 10 s:
//   * the model at reduction levels 0-3 against the point-mass MuJoCo model of the
//     same level (same equivalent masses: must agree to the last digits), and against
//     the rigid-body MuJoCo model (distributed masses: "the real robot"),
//     without payload and with --payload;
//   * the payload misparameterisation: the full model with --misparam kg against the
//     truth with --payload kg;
//   * the shaft as the rigid robot has it (model.shaft: rigid) at levels 0 and 2 (the
//     levels with a shaft) against the rigid-body MuJoCo model.
// E(t) = sum_i |tau_i - tau_i,n| / max|tau_n| (max over the trajectory and drives).
// The robot's own `payload` key is not used: the two cases are 0 and --payload.
//
// Writes into DIR (created if needed):
//   trajectory.csv              t, x, y, z, xd..zdd, q1..q3 [s, m, m/s, m/s^2, rad]
//   torques_<g>g.csv            t, tau_i of the model per level (model_L<k>_tau<i>; with the rigid
//                               shaft model_L0r_tau<i>, model_L2r_tau<i>), of the point-mass
//                               MuJoCo model per level (mj_point_L<k>_tau<i>), of the rigid MuJoCo
//                               model (mj_rigid_tau<i>) [N m], for payload <g> grams; the payload
//                               case also model_L0_mis_tau<i> (misparameterised)
//   error_<g>g.csv              t, E_point_L<k>, E_rigid_L<k>, E_rigid_L0r, E_rigid_L2r (and
//                               E_point_mis, E_rigid_mis)
//   summary.csv                 the printed table
// Numbers with 17 significant digits. Exit status 0, or 1 with one line on stderr.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "delta/config/robot.hpp"
#include "delta/config/yaml.hpp"
#include "delta/model/kinematics.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/sim/mujoco/inverse.hpp"
#include "delta/sim/mujoco/validation.hpp"

namespace dm = delta::model;
namespace mj = delta::sim::mujoco;

namespace {

struct Failure {
  std::string what;
};

void fail_if(bool bad, const std::string& what) {
  if (bad) throw Failure{what};
}

/// A CSV file written column by column: header, then rows of doubles (%.17g).
class Csv {
 public:
  explicit Csv(const std::filesystem::path& path) : path_(path.string()) {
    f_ = std::fopen(path_.c_str(), "w");
    fail_if(f_ == nullptr, path_ + ": cannot open for writing");
  }
  ~Csv() {
    if (f_ != nullptr) std::fclose(f_);
  }
  Csv(const Csv&) = delete;
  Csv& operator=(const Csv&) = delete;
  void add(const std::string& name, std::vector<double> values) {
    names_.push_back(name);
    cols_.push_back(std::move(values));
  }
  void write() {
    for (std::size_t c = 0; c < names_.size(); ++c) std::fprintf(f_, c ? ",%s" : "%s", names_[c].c_str());
    std::fputc('\n', f_);
    const std::size_t n = cols_.empty() ? 0 : cols_[0].size();
    for (std::size_t r = 0; r < n; ++r) {
      for (std::size_t c = 0; c < cols_.size(); ++c) std::fprintf(f_, c ? ",%.17g" : "%.17g", cols_[c][r]);
      std::fputc('\n', f_);
    }
    fail_if(std::fclose(f_) != 0, path_ + ": write failed");
    f_ = nullptr;
  }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  std::vector<std::string> names_;
  std::vector<std::vector<double>> cols_;
};

std::vector<double> component(const mj::TorqueSeries& tau, int i) {
  std::vector<double> v(tau.size());
  for (std::size_t k = 0; k < tau.size(); ++k) v[k] = tau[k][i];
  return v;
}

void add_torques(Csv& csv, const std::string& prefix, const mj::TorqueSeries& tau) {
  for (int i = 0; i < 3; ++i) csv.add(prefix + "_tau" + std::to_string(i + 1), component(tau, i));
}

dm::Params with_shaft(dm::Params P, dm::ShaftModel shaft) {
  P.raw.shaft = shaft;
  return P;
}

mj::TorqueSeries model_series(const dm::Params& P, int level, double payload, const std::vector<double>& t) {
  mj::TorqueSeries tau;
  std::string err;
  fail_if(!mj::model_torques(P, static_cast<dm::Reduction>(level), payload, t, tau, err), err);
  return tau;
}

mj::TorqueSeries mujoco_series(const dm::Params& P, mj::BodyModel kind, int level, double payload,
                               const std::vector<double>& t, mj::SolveDiagnostics& diag) {
  mj::ModelSpec spec;
  spec.kind = kind;
  spec.reduction = static_cast<dm::Reduction>(level);
  spec.payload = payload;
  // Smallest regularisation MuJoCo accepts with margin (mjMINVAL = 1e-15): the
  // point-mass comparison then shows the agreement of the formulas, not of it.
  spec.tiny_inertia = 1e-12;
  spec.tiny_mass = 1e-12;
  std::string err;
  auto ci = mj::ConstrainedInverse::create(P, spec, err);
  fail_if(!ci, err);
  mj::TorqueSeries tau;
  fail_if(!mj::mujoco_torques(*ci, t, tau, diag, err), err);
  return tau;
}

struct Row {
  std::string model;
  double payload_model, payload_true;
  mj::ErrorStats point, rigid;
  bool has_point;
  int level = 0;   ///< -1: misparameterised payload
  int shaft = 0;   ///< 0 equivalent, 1 rigid (model.shaft)
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"delta-validate: the model against MuJoCo multibody models on the test trajectory"};
  std::string config_path, out_dir;
  double rate = 1000.0, payload = 0.5, misparam = 0.45;
  app.add_option("--config", config_path, "robot configuration (YAML)")->required();
  app.add_option("--out", out_dir, "output directory for the CSV files")->required();
  app.add_option("--rate", rate, "sampling rate along the 10 s trajectory [Hz]")->check(CLI::Range(1.0, 1e5));
  app.add_option("--payload", payload, "payload of the loaded case [kg], > 0")->check(CLI::Range(1e-6, 100.0));
  app.add_option("--misparam", misparam, "payload the misparameterised model assumes [kg]")
      ->check(CLI::Range(0.0, 100.0));
  CLI11_PARSE(app, argc, argv);

  try {
    dm::Params P;
    try {
      P = delta::config::load_robot_config(config_path).params;
    } catch (const delta::config::ConfigError& e) {
      throw Failure{e.what()};
    }
    // The MuJoCo models carry no joint friction and the levels are the report's: the
    // model is compared without friction, with the shaft model the row names.
    P.raw.friction = dm::Friction{};
    const dm::Params Pe = with_shaft(P, dm::ShaftModel::Equivalent);
    const dm::Params Pr = with_shaft(P, dm::ShaftModel::Rigid);
    P = Pe;
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    fail_if(static_cast<bool>(ec), out_dir + ": cannot create directory: " + ec.message());
    const std::filesystem::path dir(out_dir);
    const std::vector<double> t = mj::sample_times(dm::kTestTrajectoryDuration, rate);

    {  // Fig. 8: the trajectory, with the crank angles
      Csv csv(dir / "trajectory.csv");
      std::vector<std::vector<double>> c(13, std::vector<double>(t.size()));
      for (std::size_t k = 0; k < t.size(); ++k) {
        const dm::CartesianSample s = dm::test_trajectory(t[k]);
        dm::KinData kd;
        const dm::Status st = dm::inverse_kinematics(P, s.p, kd);
        fail_if(!st.ok(), "trajectory at t = " + std::to_string(t[k]) + " s: " + dm::describe(st.code));
        c[0][k] = t[k];
        for (int i = 0; i < 3; ++i) {
          c[1 + i][k] = s.p[i];
          c[4 + i][k] = s.pd[i];
          c[7 + i][k] = s.pdd[i];
          c[10 + i][k] = kd.q[i];
        }
      }
      const char* names[13] = {"t", "x", "y", "z", "xd", "yd", "zd", "xdd", "ydd", "zdd", "q1", "q2", "q3"};
      for (int j = 0; j < 13; ++j) csv.add(names[j], c[j]);
      csv.write();
    }

    std::vector<Row> rows;
    Row mis_row{};
    double worst_residual = 0.0, worst_violation = 0.0;
    for (const double m : {0.0, payload}) {
      const std::string tag = std::to_string(static_cast<long>(std::lround(m * 1000.0))) + "g";
      Csv tq(dir / ("torques_" + tag + ".csv"));
      Csv er(dir / ("error_" + tag + ".csv"));
      tq.add("t", t);
      er.add("t", t);
      mj::SolveDiagnostics diag;
      const mj::TorqueSeries rigid = mujoco_series(P, mj::BodyModel::Rigid, 0, m, t, diag);
      worst_residual = std::fmax(worst_residual, diag.max_residual);
      worst_violation = std::fmax(worst_violation, diag.max_violation);
      for (int level = 0; level < 4; ++level) {
        const mj::TorqueSeries mod = model_series(P, level, m, t);
        const mj::TorqueSeries pt = mujoco_series(P, mj::BodyModel::PointMass, level, m, t, diag);
        worst_residual = std::fmax(worst_residual, diag.max_residual);
        worst_violation = std::fmax(worst_violation, diag.max_violation);
        const std::string L = "L" + std::to_string(level);
        add_torques(tq, "model_" + L, mod);
        add_torques(tq, "mj_point_" + L, pt);
        const auto e_pt = mj::error_series(mod, pt);
        const auto e_rg = mj::error_series(mod, rigid);
        er.add("E_point_" + L, e_pt);
        er.add("E_rigid_" + L, e_rg);
        rows.push_back({"level " + std::to_string(level), m, m, mj::error_stats(e_pt, t),
                        mj::error_stats(e_rg, t), true, level, 0});
        if (level == 0 && m > 0.0) {
          // Misparameterised payload: the full model believes `misparam`, truth is m.
          const mj::TorqueSeries mis = model_series(P, 0, misparam, t);
          add_torques(tq, "model_L0_mis", mis);
          const auto e_mp = mj::error_series(mis, pt);
          const auto e_mr = mj::error_series(mis, rigid);
          er.add("E_point_mis", e_mp);
          er.add("E_rigid_mis", e_mr);
          mis_row = Row{"level 0, misparam.", misparam, m, mj::error_stats(e_mp, t),
                        mj::error_stats(e_mr, t), true, -1, 0};
        }
      }
      for (const int level : {0, 2}) {  // the levels with a shaft, shaft as the rigid robot's
        const mj::TorqueSeries mod = model_series(Pr, level, m, t);
        const std::string L = "L" + std::to_string(level) + "r";
        add_torques(tq, "model_" + L, mod);
        const auto e_rg = mj::error_series(mod, rigid);
        er.add("E_rigid_" + L, e_rg);
        rows.push_back({"level " + std::to_string(level) + ", rigid shaft", m, m, mj::ErrorStats{},
                        mj::error_stats(e_rg, t), false, level, 1});
      }
      add_torques(tq, "mj_rigid", rigid);
      tq.write();
      er.write();
    }

    if (payload > 0.0) rows.push_back(mis_row);
    Csv sum(dir / "summary.csv");
    std::vector<double> lvl, shf, pm, pt, pmax, prms, rmax, rrms;
    std::printf("E(t) = sum_i |tau_i - tau_i,n| / max|tau_n| on the test trajectory, %g s at %g Hz\n",
                dm::kTestTrajectoryDuration, rate);
    std::printf("| model | payload model [kg] | payload true [kg] | E_max vs point-mass MuJoCo (same level) | "
                "E_rms | E_max vs rigid MuJoCo | E_rms |\n|---|---|---|---|---|---|---|\n");
    for (const Row& r : rows) {
      if (r.has_point)
        std::printf("| %s | %.2f | %.2f | %.3e | %.3e | %.3e | %.3e |\n", r.model.c_str(), r.payload_model,
                    r.payload_true, r.point.e_max, r.point.e_rms, r.rigid.e_max, r.rigid.e_rms);
      else
        std::printf("| %s | %.2f | %.2f | - | - | %.3e | %.3e |\n", r.model.c_str(), r.payload_model, r.payload_true,
                    r.rigid.e_max, r.rigid.e_rms);
      lvl.push_back(r.level);
      shf.push_back(r.shaft);
      pm.push_back(r.payload_model);
      pt.push_back(r.payload_true);
      pmax.push_back(r.has_point ? r.point.e_max : NAN);
      prms.push_back(r.has_point ? r.point.e_rms : NAN);
      rmax.push_back(r.rigid.e_max);
      rrms.push_back(r.rigid.e_rms);
    }
    std::printf("(misparam. row: point-mass MuJoCo of level 0 with the true payload; "
                "largest LS residual %.1e, constraint violation %.1e m)\n",
                worst_residual, worst_violation);
    sum.add("level", lvl);  // -1: level 0 with the misparameterised payload
    sum.add("shaft", shf);  // 0: equivalent (the report's m_T1, m_T2), 1: rigid (model.shaft: rigid)
    sum.add("payload_model", pm);
    sum.add("payload_true", pt);
    sum.add("E_max_point", pmax);
    sum.add("E_rms_point", prms);
    sum.add("E_max_rigid", rmax);
    sum.add("E_rms_rigid", rrms);
    sum.write();
  } catch (const Failure& f) {
    std::fprintf(stderr, "delta-validate: %s\n", f.what.c_str());
    return 1;
  }
  return 0;
}
