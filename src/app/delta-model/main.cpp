// delta-model: runs the robot model (inverse kinematics, joint velocities and
// accelerations, inverse dynamics) on a Cartesian trajectory file.
//
//   delta-model --config FILE.yaml --in TRAJ.csv --out OUT.csv [--reduction N]
//   delta-model --write-test-trajectory FILE [--rate HZ] [--duration S] [--positions-only]
//
// Exit status: 0 success, 1 bad input (config, trajectory, unreachable pose) or an
// output error, 2 bad command line. Errors are one line on stderr naming the file, the
// line and the key or column; OUT.csv is written to a temporary file in its directory
// and renamed at the end, so a failed run leaves no partial OUT.csv.
#include <CLI/CLI.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "delta/config/atomic_file.hpp"
#include "delta/config/robot.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/model/dynamics.hpp"
#include "delta/model/estimator.hpp"
#include "delta/model/trajectory.hpp"

namespace {

using namespace delta;

// Offline derivative estimate: a centred least-squares polynomial fit (see --help).
constexpr int kFitWindow = 9;
constexpr int kFitOrder = 4;

const char* kDescription =
    "Runs the delta robot model on a Cartesian trajectory: inverse kinematics (knee-out\n"
    "branch), joint velocities and accelerations, and the inverse dynamic model\n"
    "(computed-torque feedforward) at the configured reduction level.\n"
    "\n"
    "TRAJ.csv: header row, then one row per sample; columns by name in any order:\n"
    "  t,x,y,z,phi                           required [s, m, m, m, rad]\n"
    "  xd,yd,zd,phid,xdd,ydd,zdd,phidd       optional, all eight or none [m/s, rad/s, m/s^2, rad/s^2]\n"
    "Without derivative columns the derivatives are estimated numerically: at each row a\n"
    "degree-4 least-squares polynomial is fitted to the 9 rows centred on it (shifted inward\n"
    "at the first and last 4 rows), on the actual time stamps. This is the non-causal\n"
    "(centred) form of the real-time estimator: the whole file is known, so no delay is\n"
    "needed and each output row refers to the time of its input row. On the report's test\n"
    "trajectory at 1 kHz it costs about 2e-5 N m torque error inside the file (BENCHMARKS.md,\n"
    "Estimator); the first and last 4 rows are extrapolated and less accurate (about 1e-2 N m).\n"
    "Give the derivative columns when they are known.\n"
    "\n"
    "OUT.csv: t,q1,q2,q3,q4,qd1,qd2,qd3,qd4,qdd1,qdd2,qdd3,qdd4,tau1,tau2,tau3,tau4\n"
    "  angles [rad] (q4 = phi), torques [N m] at the crank (joint side, before any gear),\n"
    "  all numbers printed with %.17g. Written to a temporary file, renamed at the end.\n"
    "\n"
    "Exit status: 0 ok; 1 bad input or output error (one line: FILE:LINE: KEY/COLUMN: reason);\n"
    "2 bad command line.";

[[noreturn]] void die(const std::string& msg, int code = 1) {
  std::fprintf(stderr, "%s\n", msg.c_str());
  std::exit(code);
}

int write_test_trajectory(const std::string& path, double rate, double duration, bool positions_only) {
  if (!(rate > 0.0) || !std::isfinite(rate)) die("delta-model: --rate: must be > 0 Hz", 2);
  if (!(duration > 0.0) || !std::isfinite(duration)) die("delta-model: --duration: must be > 0 s", 2);
  const long n = std::lround(duration * rate);
  std::vector<model::CartesianSample> s;
  s.reserve(static_cast<std::size_t>(n) + 1);
  for (long k = 0; k <= n; ++k) s.push_back(model::test_trajectory(static_cast<double>(k) / rate));
  if (!config::write_trajectory_csv(path, s, !positions_only))
    die(path + ": cannot write: " + std::strerror(errno));
  return 0;
}

std::string chain_message(const config::TrajectoryFile& tf, std::size_t row, model::Status st) {
  const auto& s = tf.samples[row];
  char pose[160];
  std::snprintf(pose, sizeof pose, "pose (x, y, z) = (%.17g, %.17g, %.17g) m at t = %.17g s",
                s.p.x(), s.p.y(), s.p.z(), s.t);
  std::string where = st.chain >= 0 ? "chain " + std::to_string(st.chain + 1) : "pose";
  return config::format_error(tf.file, tf.lines[row], where,
                              std::string(model::describe(st.code)) + ": " + pose);
}

int run_model(const std::string& cfg_path, const std::string& in_path, const std::string& out_path,
              const std::string& reduction_text) {
  config::RobotConfig rc;
  config::TrajectoryFile tf;
  try {
    rc = config::load_robot_config(cfg_path);
    tf = config::read_trajectory_csv(in_path);
  } catch (const config::ConfigError& e) {
    die(e.what());
  }
  if (!reduction_text.empty() && !config::parse_reduction(reduction_text, rc.reduction))
    die("delta-model: --reduction: '" + reduction_text + "' is not a level (expected 0, 1, 2 or 3)", 2);

  if (!tf.has_derivatives) {
    if (tf.samples.size() <= static_cast<std::size_t>(kFitOrder))
      die(config::format_error(tf.file, tf.lines.back(), "",
                               std::to_string(tf.samples.size()) +
                                   " rows without derivative columns (expected at least " +
                                   std::to_string(kFitOrder + 1) + " to estimate them)"));
    if (!model::estimate_derivatives_centred(tf.samples, kFitWindow, kFitOrder))
      die(config::format_error(tf.file, 0, "t", "time stamps do not allow a derivative fit"));
  }

  const model::Params& P = rc.params;
  std::vector<double> rows;
  rows.reserve(tf.samples.size() * 17);
  for (std::size_t i = 0; i < tf.samples.size(); ++i) {
    const model::CartesianSample& s = tf.samples[i];
    model::KinData kd;
    model::Status st = model::inverse_kinematics(P, s.p, kd);
    if (st.ok()) st = model::differential_kinematics(P, s.pd, s.pdd, kd);
    model::Vec4 tau = model::Vec4::Zero();
    if (st.ok()) {
      const model::MassModel m = model::mass_model(P, rc.reduction, P.raw.inertia.payload, s.p);
      st = model::inverse_dynamics(P, m, kd, s.phid, s.phidd, tau);
    }
    if (!st.ok()) die(chain_message(tf, i, st));
    const double r[17] = {s.t,      kd.q[0],  kd.q[1],  kd.q[2],  s.phi,   kd.qd[0],
                          kd.qd[1], kd.qd[2], s.phid,   kd.qdd[0], kd.qdd[1], kd.qdd[2],
                          s.phidd,  tau[0],   tau[1],   tau[2],   tau[3]};
    for (double v : r) {
      if (!std::isfinite(v)) {
        die(config::format_error(tf.file, tf.lines[i], "", "the model gave a non-finite value"));
      }
      rows.push_back(v);
    }
  }

  config::AtomicFile out;
  if (!out.open(out_path)) die(out_path + ": cannot write: " + std::strerror(errno));
  std::FILE* f = out.stream();
  std::fputs("t,q1,q2,q3,q4,qd1,qd2,qd3,qd4,qdd1,qdd2,qdd3,qdd4,tau1,tau2,tau3,tau4\n", f);
  for (std::size_t i = 0; i < rows.size(); i += 17) {
    for (std::size_t j = 0; j < 17; ++j) std::fprintf(f, j == 0 ? "%.17g" : ",%.17g", rows[i + j]);
    std::fputc('\n', f);
  }
  if (!out.commit()) die(out_path + ": cannot write: " + std::strerror(errno));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kDescription, "delta-model"};
  std::string cfg, in, out, reduction, test_out;
  double rate = 1000.0, duration = model::kTestTrajectoryDuration;
  bool positions_only = false;
  app.add_option("--config", cfg, "robot configuration (YAML: robot:, model:)");
  app.add_option("--in", in, "input trajectory CSV");
  app.add_option("--out", out, "output CSV (replaced only on success)");
  app.add_option("--reduction", reduction, "reduction level 0..3, overrides model.reduction");
  auto* wt = app.add_option("--write-test-trajectory", test_out,
                            "write the report's test trajectory (50)-(52) as TRAJ.csv and exit");
  auto* rt = app.add_option("--rate", rate, "test trajectory sample rate [Hz] (default 1000)");
  auto* dt = app.add_option("--duration", duration, "test trajectory duration [s] (default 10)");
  auto* po = app.add_flag("--positions-only", positions_only,
                          "test trajectory without derivative columns");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    die(std::string("delta-model: ") + e.what() + " (see --help)", 2);
  }

  if (!test_out.empty()) {
    if (!cfg.empty() || !in.empty() || !out.empty() || !reduction.empty())
      die("delta-model: --write-test-trajectory takes no --config/--in/--out/--reduction", 2);
    return write_test_trajectory(test_out, rate, duration, positions_only);
  }
  (void)wt;
  if (rt->count() + dt->count() + po->count() > 0)
    die("delta-model: --rate/--duration/--positions-only need --write-test-trajectory", 2);
  if (cfg.empty() || in.empty() || out.empty())
    die("delta-model: --config, --in and --out are required (see --help)", 2);
  return run_model(cfg, in, out, reduction);
}
