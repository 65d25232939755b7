// delta-model, driven as a program: outputs against the library, and every bad input
// of the interface (exit status, the one-line message, no OUT.csv left behind).
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "delta/config/robot.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/model/dynamics.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kBin = DELTA_MODEL_BIN;
const std::string kConfig = DELTA_SOURCE_DIR "/config/delta.yaml";

struct RunResult {
  int status = -1;
  std::string err;
};

class DeltaModelCli : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "delta_model_cli_XXXXXX").string();
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  RunResult run(const std::string& args) const {
    const std::string errf = path("stderr.txt");
    const std::string cmd = kBin + " " + args + " >/dev/null 2>" + errf;
    const int st = std::system(cmd.c_str());
    RunResult r;
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.err = read_text(errf);
    fs::remove(errf);
    return r;
  }
  static std::string read_text(const std::string& file) {
    std::ifstream in(file);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  // Expects a failure with exit status `code` and one line containing every part;
  // afterwards the directory holds nothing named out.csv*.
  void expect_failure(const std::string& args, int code, std::vector<std::string> parts) const {
    const RunResult r = run(args);
    EXPECT_EQ(r.status, code) << args << "\n" << r.err;
    ASSERT_FALSE(r.err.empty()) << args;
    EXPECT_EQ(r.err.back(), '\n');
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "more than one line: " << r.err;
    for (const auto& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "'" << p << "' not in: " << r.err;
    for (const auto& e : fs::directory_iterator(dir_))
      EXPECT_NE(e.path().filename().string().rfind("out.csv", 0), 0u) << "left behind: " << e.path();
  }
  std::string model_args(const std::string& cfg, const std::string& in) const {
    return "--config " + cfg + " --in " + in + " --out " + path("out.csv");
  }
  std::string good_traj() const {
    return write("in.csv", "t,x,y,z,phi\n0,0,0,-0.7556,0\n0.001,0.001,0,-0.7556,0\n"
                           "0.002,0.002,0,-0.7556,0\n0.003,0.003,0,-0.7556,0\n"
                           "0.004,0.004,0,-0.7556,0\n0.005,0.005,0,-0.7556,0\n");
  }
  std::string config_with(const std::string& from, const std::string& to) const {
    std::string s = read_text(kConfig);
    const auto pos = s.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    if (pos != std::string::npos) s.replace(pos, from.size(), to);
    return write("bad.yaml", s);
  }
  static int line_of(const std::string& file, const std::string& needle) {
    std::ifstream in(file);
    std::string l;
    for (int n = 1; std::getline(in, l); ++n)
      if (l.find(needle) != std::string::npos) return n;
    return 0;
  }
  // The configuration edited by config_with(from, to) is refused (exit status 1) with
  // "CFG:LINE: message", LINE the first line of the edited file containing `at`; with an
  // empty `at` the message names the file and `message`, at any line.
  void expect_config_error(const std::string& from, const std::string& to, const std::string& at,
                           const std::string& message) const {
    const auto cfg = config_with(from, to);
    if (at.empty()) {
      expect_failure(model_args(cfg, good_traj()), 1, {cfg + ":", message});
      return;
    }
    const int line = line_of(cfg, at);
    ASSERT_GT(line, 0) << at;
    expect_failure(model_args(cfg, good_traj()), 1, {cfg + ":" + std::to_string(line) + ": " + message});
  }

  fs::path dir_;
};

std::vector<std::vector<double>> read_csv(const std::string& p, std::string& header) {
  std::ifstream in(p);
  std::getline(in, header);
  std::vector<std::vector<double>> rows;
  std::string l;
  while (std::getline(in, l)) {
    std::vector<double> r;
    std::stringstream ss(l);
    std::string f;
    while (std::getline(ss, f, ',')) r.push_back(std::strtod(f.c_str(), nullptr));
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

TEST_F(DeltaModelCli, ExactDerivativesMatchTheLibraryToTheLastBit) {
  const std::string traj = path("traj.csv");
  ASSERT_EQ(run("--write-test-trajectory " + traj + " --rate 1000 --duration 0.05").status, 0);
  ASSERT_EQ(run(model_args(kConfig, traj) + " --reduction 2").status, 0);
  std::string header;
  const auto rows = read_csv(path("out.csv"), header);
  EXPECT_EQ(header, "t,q1,q2,q3,q4,qd1,qd2,qd3,qd4,qdd1,qdd2,qdd3,qdd4,tau1,tau2,tau3,tau4");
  ASSERT_EQ(rows.size(), 51u);
  const auto rc = delta::config::load_robot_config(kConfig);
  const auto tf = delta::config::read_trajectory_csv(traj);
  ASSERT_TRUE(tf.has_derivatives);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 17u);
    const auto& s = tf.samples[i];
    delta::model::KinData kd;
    ASSERT_TRUE(delta::model::inverse_kinematics(rc.params, s.p, kd).ok());
    ASSERT_TRUE(delta::model::differential_kinematics(rc.params, s.pd, s.pdd, kd).ok());
    const auto m = delta::model::mass_model(rc.params, delta::model::Reduction::NoRodMass, 0.0, s.p);
    delta::model::Vec4 tau;
    ASSERT_TRUE(delta::model::inverse_dynamics(rc.params, m, kd, s.phid, s.phidd, tau).ok());
    EXPECT_EQ(rows[i][0], s.t);
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(rows[i][1 + j], kd.q[j]);  // %.17g round-trips exactly
      EXPECT_EQ(rows[i][5 + j], kd.qd[j]);
      EXPECT_EQ(rows[i][9 + j], kd.qdd[j]);
      EXPECT_EQ(rows[i][13 + j], tau[j]);
    }
    EXPECT_EQ(rows[i][16], tau[3]);
  }
}

TEST_F(DeltaModelCli, EstimatedDerivativesCloseToExact) {
  const std::string exact = path("exact.csv"), pos = path("pos.csv");
  ASSERT_EQ(run("--write-test-trajectory " + exact + " --duration 0.3").status, 0);
  ASSERT_EQ(run("--write-test-trajectory " + pos + " --duration 0.3 --positions-only").status, 0);
  ASSERT_EQ(run(model_args(kConfig, exact)).status, 0);
  std::string h;
  const auto a = read_csv(path("out.csv"), h);
  ASSERT_EQ(run(model_args(kConfig, pos)).status, 0);
  const auto b = read_csv(path("out.csv"), h);
  ASSERT_EQ(a.size(), b.size());
  // Interior rows: a centred degree-4 fit over 9 samples, error O(h^4) (BENCHMARKS.md:
  // 3.5e-7 of max|tau| at 1 kHz). The first and last 4 rows use windows shifted inward,
  // i.e. extrapolation, and are checked against the report's own 1e-3 criterion.
  double worst = 0.0, worst_end = 0.0, tau_max = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool end = i < 4 || i + 4 >= a.size();
    for (int j = 13; j < 16; ++j) {
      (end ? worst_end : worst) = std::max(end ? worst_end : worst, std::fabs(a[i][j] - b[i][j]));
      tau_max = std::max(tau_max, std::fabs(a[i][j]));
    }
  }
  EXPECT_LT(worst / tau_max, 1e-6) << worst;
  EXPECT_LT(worst_end / tau_max, 1e-3) << worst_end;
  EXPECT_GT(worst, 0.0);  // really estimated, not copied
}

TEST_F(DeltaModelCli, ReductionOverrides) {
  const std::string traj = path("traj.csv");
  ASSERT_EQ(run("--write-test-trajectory " + traj + " --duration 0.01").status, 0);
  ASSERT_EQ(run(model_args(kConfig, traj) + " --reduction 0").status, 0);
  std::string h;
  const auto full = read_csv(path("out.csv"), h);
  ASSERT_EQ(run(model_args(kConfig, traj) + " --reduction 3").status, 0);
  const auto red = read_csv(path("out.csv"), h);
  EXPECT_NE(full[5][13], red[5][13]);
  fs::remove(path("out.csv"));
  expect_failure(model_args(kConfig, traj) + " --reduction 5", 2, {"--reduction", "'5'", "expected 0, 1, 2 or 3"});
}

TEST_F(DeltaModelCli, MissingConfigFile) {
  expect_failure(model_args(path("nope.yaml"), good_traj()), 1,
                 {path("nope.yaml") + ": cannot read: No such file or directory"});
}

TEST_F(DeltaModelCli, MalformedYaml) {
  const auto cfg = write("m.yaml", "robot:\n  geometry: {r_a: 0.2, r_b: [1, 2\nmodel: {}\n");
  expect_failure(model_args(cfg, good_traj()), 1, {cfg + ":", "malformed YAML"});
}

TEST_F(DeltaModelCli, UnknownKey) {
  expect_config_error("    l_TO: 0.0", "    l_TO: 0.0\n    l_TX: 1.0", "l_TX", "robot.geometry.l_TX: unknown key");
}

TEST_F(DeltaModelCli, MissingKey) {
  expect_config_error("    m_AB: 0.9109892", "", "", "robot.inertia.m_AB: missing key");
}

TEST_F(DeltaModelCli, WrongType) {
  expect_config_error("l_b: 0.8899", "l_b: [0.8899]", "l_b:", "robot.geometry.l_b: got a sequence (expected a number)");
}

TEST_F(DeltaModelCli, InvalidParameterAtItsLine) {
  expect_config_error("Theta_BC: 0.0065928", "Theta_BC: 0.5", "Theta_BC:", "robot.inertia.Theta_BC: inconsistent");
}

TEST_F(DeltaModelCli, MissingTrajectory) {
  expect_failure(model_args(kConfig, path("none.csv")), 1, {path("none.csv") + ": cannot read"});
}

TEST_F(DeltaModelCli, NaNInTrajectory) {
  const auto in = write("in.csv", "t,x,y,z,phi\n0,0,0,-0.7556,0\n0.001,0,NaN,-0.7556,0\n");
  expect_failure(model_args(kConfig, in), 1, {in + ":3: y: 'NaN' is not finite"});
}

TEST_F(DeltaModelCli, WrongFieldCount) {
  const auto in = write("in.csv", "t,x,y,z,phi\n0,0,0,-0.7556,0\n0.001,0,0,-0.7556\n");
  expect_failure(model_args(kConfig, in), 1, {in + ":3: 4 fields (expected 5"});
}

TEST_F(DeltaModelCli, TimeNotIncreasing) {
  const auto in = write("in.csv", "t,x,y,z,phi\n0,0,0,-0.7556,0\n0.002,0,0,-0.7556,0\n"
                                  "0.001,0,0,-0.7556,0\n");
  expect_failure(model_args(kConfig, in), 1, {in + ":4: t: time 0.001 not after 0.002", "strictly increasing"});
}

TEST_F(DeltaModelCli, UnreachablePoseNamesLineAndChain) {
  std::string text = "t,x,y,z,phi\n";
  for (int i = 0; i < 6; ++i) {
    char row[96];
    // row 4 of the file (i = 2) is far out along +x: beyond chain 1's reach
    std::snprintf(row, sizeof row, "%g,%g,0,-0.7556,0\n", i * 1e-3, i == 2 ? 1.4 : 0.0);
    text += row;
  }
  const auto in = write("in.csv", text);
  expect_failure(model_args(kConfig, in), 1, {in + ":4: chain ", "(x, y, z) = (1.3999999999999999"});
}

TEST_F(DeltaModelCli, CommandLineErrors) {
  expect_failure("--config " + kConfig + " --in " + good_traj(), 2, {"--out"});
  expect_failure("--bogus", 2, {"delta-model: "});
}

TEST_F(DeltaModelCli, ExistingOutputUntouchedOnFailure) {
  write("out.csv", "previous\n");
  const auto in = write("in.csv", "t,x,y,z,phi\n0,0,0,-0.7556,0\n0,0,0,-0.7556,0\n");
  const RunResult r = run(model_args(kConfig, in));
  EXPECT_EQ(r.status, 1);
  std::ifstream f(path("out.csv"));
  std::string l;
  std::getline(f, l);
  EXPECT_EQ(l, "previous");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.path().filename() != "in.csv" ? 1 : 0;
  EXPECT_EQ(files, 1);  // only out.csv: no temporary left
}
