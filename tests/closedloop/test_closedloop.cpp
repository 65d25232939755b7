// The closed-loop bench in one process (delta-closedloop sim: the node, four simulated
// CiA 402 drives in lock-step and the rigid-body MuJoCo robot with 0.5 kg, on a simulated
// clock), on a shortened run (ramp 1 s + 1 s of the test trajectory), and the bench's own
// pieces: the ramped trajectory, the evaluation's alignment, the capture check.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "closedloop.hpp"

namespace cl = delta::closedloop;

namespace {

std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Runs one in-process run and returns its figures (empty name on failure).
cl::Result run(const std::string& name, const std::string& mode, int red, double belief, int* status = nullptr) {
  const std::string dir = ::testing::TempDir();
  const std::string res = dir + "cl-" + name + ".txt";
  std::remove(res.c_str());
  const std::string cmd = std::string(DELTA_CLOSEDLOOP) + " sim --config " + DELTA_CLOSEDLOOP_YAML + " --name " + name +
                          " --mode " + mode + " --reduction " + std::to_string(red) + " --belief " + std::to_string(belief) +
                          " --duration 2 --ramp 1 --trajectory " + dir + "cl-" + name + "-traj.csv --telemetry " + dir +
                          "cl-" + name + "-tel.csv --result " + res + " >/dev/null";
  const int rc = std::system(cmd.c_str());
  if (status != nullptr) *status = rc;
  return cl::parse_result(slurp(res));
}

double num(const cl::Result& r, const char* k) { return r.count(k) ? std::strtod(r.at(k).c_str(), nullptr) : NAN; }

}  // namespace

TEST(ClosedLoopTrajectory, StartsAtRestAndIsTheTestTrajectoryAfterTheRamp) {
  const auto v = cl::ramped_test_trajectory(0.004, 1.0, 2.0);
  ASSERT_EQ(v.size(), 501u);
  const auto t0 = delta::model::test_trajectory(0.0);
  EXPECT_LT((v[0].p - t0.p).norm(), 1e-15);
  EXPECT_LT(v[0].pd.norm(), 1e-15);
  EXPECT_LT(v[0].pdd.norm(), 1e-15);
  for (std::size_t k = 250; k < v.size(); ++k) {  // t >= 1 s: exactly the report's trajectory
    const auto s = delta::model::test_trajectory(v[k].t);
    EXPECT_LT((v[k].p - s.p).norm(), 1e-12);
    EXPECT_LT((v[k].pd - s.pd).norm(), 1e-12);
  }
  // derivatives of the blend against central differences on a fine grid (h = 10 us:
  // the truncation error h^2/6 |p'''| is below 1e-6 m/s here)
  const auto w = cl::ramped_test_trajectory(1e-5, 1.0, 1.0);
  for (std::size_t k = 1; k + 1 < w.size(); k += 997) {
    const auto fd = (w[k + 1].p - w[k - 1].p) / 2e-5;
    const auto fdd = (w[k + 1].pd - w[k - 1].pd) / 2e-5;
    EXPECT_LT((fd - w[k].pd).norm(), 1e-5) << k;
    EXPECT_LT((fdd - w[k].pdd).norm(), 1e-3) << k;
  }
}

TEST(ClosedLoopEvaluate, FindsTheLagOfAShiftedMeasurement) {
  // measured = desired delayed by 2 rows: zero error at lag 2 only
  const auto traj = cl::ramped_test_trajectory(0.004, 0.2, 0.6);
  std::vector<cl::Row> rows;
  for (std::size_t k = 0; k < traj.size(); ++k) {
    cl::Row r;
    r.cycle = k;
    r.state = 3;
    r.p_d = {traj[k].p.x(), traj[k].p.y(), traj[k].p.z(), traj[k].phi};
    const auto& m = traj[k >= 2 ? k - 2 : 0];
    r.p = {m.p.x(), m.p.y(), m.p.z()};
    rows.push_back(r);
  }
  const cl::Metrics m = cl::evaluate(rows, traj, 0.2, 2);
  EXPECT_LT(m.rms_m, 1e-15);
  EXPECT_GT(m.rms_by_lag[1], 1e-3);
  EXPECT_GT(m.rms_by_lag[3], 1e-3);
}

TEST(ClosedLoopCapture, FlagsASetpointAfterTheStopAndATorqueAboveTheLimit) {
  const std::string p = ::testing::TempDir() + "cl-capture.log";
  {
    std::ofstream f(p);
    for (int n = 1; n <= 4; ++n) f << "(1.0) vcan0 18" << n << "#270000000000\n";     // enabled
    f << "(1.1) vcan0 201#0F0000000000\n(1.1) vcan0 301#00000000E803\n";             // 1000 permille = 60 N m: fine
    f << "(1.2) vcan0 302#00000000A00F\n";                                             // 4000 permille = 240 N m: too much
    for (int n = 1; n <= 4; ++n) f << "(1.3) vcan0 18" << n << "#400000000000\n";     // switch on disabled
    f << "(1.4) vcan0 301#000000000A00\n";                                             // offset after the stop
  }
  const cl::CaptureCheck c = cl::check_capture(p, cl::CaptureLimits{});
  EXPECT_TRUE(c.enabled_seen);
  EXPECT_TRUE(c.disabled_at_end);
  EXPECT_EQ(c.out_of_limits, 1u);
  EXPECT_EQ(c.setpoints_after_stop, 1u);
}

TEST(ClosedLoopBench, ComputedTorqueFeedforwardRunIsAlignedAndDeterministic) {
  int rc = -1;
  const cl::Result a = run("ct_a", "csp_torque", 0, 0.5, &rc);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(a.at("states"), "idle>booting>enabling>running>stopping>stopped>idle");
  // the desired pose of cycle n meets the feedback of cycle n + 2 (setpoint acts at the
  // next SYNC, feedback of that SYNC arrives one cycle later): lag 2 is the best match
  std::vector<double> lag;
  std::stringstream s(a.at("rms_by_lag"));
  std::string x;
  while (std::getline(s, x, ',')) lag.push_back(std::strtod(x.c_str(), nullptr));
  ASSERT_EQ(lag.size(), 5u);
  for (std::size_t L = 0; L < 5; ++L)
    if (L != 2) {
      EXPECT_GT(lag[L], 3.0 * lag[2]) << L;
    }
  EXPECT_LT(num(a, "rms_m"), 5e-3);
  // the same run again: the same figures to the last digit (lock-step, simulated clock)
  const cl::Result b = run("ct_b", "csp_torque", 0, 0.5, &rc);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(a.at("rms_m"), b.at("rms_m"));
  EXPECT_EQ(a.at("max_m"), b.at("max_m"));
  EXPECT_EQ(a.at("peak_tau"), b.at("peak_tau"));
}

TEST(ClosedLoopBench, FeedforwardBeatsNoFeedforwardTwentyFold) {
  int rc = -1;
  const cl::Result none = run("none", "csp_none", 0, 0.5, &rc);
  ASSERT_EQ(rc, 0);
  const cl::Result ct = run("ct", "csp_torque", 0, 0.5, &rc);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(none.at("states"), "idle>booting>enabling>running>stopping>stopped>idle");
  EXPECT_GE(num(none, "rms_m") / num(ct, "rms_m"), 20.0);
}

TEST(ClosedLoopBench, SyncConsumerBehindALockStepClockGivesTheProducersRun) {
  // The node as SYNC consumer with the drives answering each SYNC before the node drains
  // (their TPDOs queue behind the SYNC, as on vcan with delta-sync): the cycle must see
  // only the frames before its SYNC, so the run is the producer's, digit for digit.
  for (const char* mode : {"csp_torque", "cst_computed_torque"}) {
    const std::string dir = ::testing::TempDir();
    auto one = [&](const std::string& name, bool consumer) {
      const std::string res = dir + "cl-" + name + ".txt";
      std::remove(res.c_str());
      const std::string cmd = std::string(DELTA_CLOSEDLOOP) + " sim --config " + DELTA_CLOSEDLOOP_YAML + " --name " +
                              name + " --mode " + mode + " --duration 1.3 --ramp 1 --trajectory " + dir + "cl-" + name +
                              "-traj.csv --telemetry " + dir + "cl-" + name + "-tel.csv --result " + res +
                              (consumer ? " --consumer" : "") + " >/dev/null";
      EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
      return cl::parse_result(slurp(res));
    };
    const cl::Result p = one("prod", false);
    const cl::Result c = one("cons", true);
    ASSERT_TRUE(p.count("rms_m") && c.count("rms_m")) << mode;
    EXPECT_EQ(c.at("syncs_without_cycle"), "0") << mode;
    EXPECT_EQ(p.at("rms_m"), c.at("rms_m")) << mode;
    EXPECT_EQ(p.at("max_m"), c.at("max_m")) << mode;
    EXPECT_EQ(p.at("peak_tau"), c.at("peak_tau")) << mode;
    EXPECT_EQ(c.at("states"), "idle>booting>enabling>running>stopping>stopped>idle") << mode;
  }
}

// --trajectory-in: the built-in trajectory written to a file and run from it is the
// built-in run, digit for digit; a trajectory without derivatives that ends at rest runs
// to the end (stop, disable) and passes; one sampled at another period is refused.
TEST(ClosedLoopBench, TrajectoryInRunsAnyTrajectoryFile) {
  const std::string dir = ::testing::TempDir();
  const std::string file = dir + "cl-in-builtin.csv";
  ASSERT_EQ(std::system((std::string(DELTA_CLOSEDLOOP) + " trajectory --out " + file +
                         " --period 0.004 --ramp 1 --duration 1.3 >/dev/null").c_str()), 0);
  auto one = [&](const std::string& name, const std::string& extra, int* rc, const char* ramp = "1") {
    const std::string res = dir + "cl-" + name + ".txt";
    std::remove(res.c_str());
    const std::string cmd = std::string(DELTA_CLOSEDLOOP) + " sim --config " + DELTA_CLOSEDLOOP_YAML + " --name " + name +
                            " --duration 1.3 --ramp " + ramp + " --drive-rate 2000 --trajectory " + dir + "cl-" + name +
                            "-traj.csv --telemetry " + dir + "cl-" + name + "-tel.csv --result " + res + " " + extra +
                            " >" + dir + "cl-" + name + ".out 2>&1";
    *rc = std::system(cmd.c_str());
    return cl::parse_result(slurp(res));
  };
  int rc = -1;
  const cl::Result builtin = one("builtin", "", &rc);
  ASSERT_EQ(rc, 0);
  const cl::Result from_file = one("fromfile", "--trajectory-in " + file, &rc);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(from_file.at("rms_m"), builtin.at("rms_m"));
  EXPECT_EQ(from_file.at("peak_tau"), builtin.at("peak_tau"));
  EXPECT_EQ(from_file.at("trajectory_in"), file);

  // A move of 0.1 m in x and 0.05 m down, rest to rest (quintic), then 0.2 s at rest:
  // poses only, the node differentiates them.
  const std::string rest = dir + "cl-in-rest.csv";
  {
    std::ofstream f(rest);
    f << "t,x,y,z,phi\n";
    for (int k = 0; k <= 200; ++k) {
      const double t = 0.004 * k, s = std::min(t / 0.6, 1.0), w = s * s * s * (10 - 15 * s + 6 * s * s);
      char line[160];
      std::snprintf(line, sizeof line, "%.17g,%.17g,0,%.17g,0\n", t, 0.1 * w, -0.7556 - 0.05 * w);
      f << line;
    }
  }
  const cl::Result r = one("rest", "--trajectory-in " + rest, &rc, "0.1");
  ASSERT_EQ(rc, 0) << slurp(dir + "cl-rest.out");
  EXPECT_EQ(r.at("states"), "idle>booting>enabling>running>stopped>idle");  // at rest: stopped at once
  EXPECT_GT(num(r, "samples"), 150.0);
  EXPECT_LT(num(r, "rms_m"), 1e-4);
  EXPECT_GT(num(r, "rms_m"), 0.0);
  // the copy the node ran keeps the file's columns (no derivatives invented)
  EXPECT_EQ(slurp(dir + "cl-rest-traj.csv").substr(0, 12), "t,x,y,z,phi\n");

  const std::string wrong = dir + "cl-in-wrong.csv";
  {
    std::ofstream f(wrong);
    f << "t,x,y,z,phi\n0,0,0,-0.7556,0\n0.002,0,0,-0.7556,0\n";
  }
  one("wrong", "--trajectory-in " + wrong, &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(slurp(dir + "cl-wrong.out").find("cl-in-wrong.csv:3: t: step"), std::string::npos)
      << slurp(dir + "cl-wrong.out");
}

// --payload-schedule and --plant-config change the simulated robot, not the controller:
// a payload picked up at 0.2 s of trajectory time that the controller does not believe
// raises the path error and the torque; a robot with friction the controller does not
// know raises the path error; bad schedules and bad plant files are refused.
TEST(ClosedLoopBench, PayloadScheduleAndPlantConfigChangeTheRobot) {
  const std::string dir = ::testing::TempDir();
  auto one = [&](const std::string& name, const std::string& extra, int* rc) {
    const std::string res = dir + "cl-" + name + ".txt";
    std::remove(res.c_str());
    const std::string cmd = std::string(DELTA_CLOSEDLOOP) + " sim --config " + DELTA_CLOSEDLOOP_YAML + " --name " + name +
                            " --duration 1.3 --ramp 1 --drive-rate 2000 --belief 0 --payload 0 --trajectory " + dir +
                            "cl-" + name + "-traj.csv --telemetry " + dir + "cl-" + name + "-tel.csv --result " + res +
                            " " + extra + " >" + dir + "cl-" + name + ".out 2>&1";
    *rc = std::system(cmd.c_str());
    return cl::parse_result(slurp(res));
  };
  int rc = -1;
  const cl::Result base = one("nopick", "", &rc);
  ASSERT_EQ(rc, 0);
  const cl::Result pick = one("pick", "--payload-schedule 0.2:0.5", &rc);
  ASSERT_EQ(rc, 0) << slurp(dir + "cl-pick.out");
  EXPECT_EQ(pick.at("payload_changes_applied"), "1");
  EXPECT_GT(num(pick, "rms_m"), 3.0 * num(base, "rms_m"));
  EXPECT_GT(num(pick, "peak_tau"), num(base, "peak_tau") + 5.0);
  // picked at 0.2 s and released at 0.4 s: only the ramp sees it (the window starts at 1 s)
  const cl::Result back = one("release", "--payload-schedule 0.2:0.5,0.4:0", &rc);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(back.at("payload_changes_applied"), "2");
  EXPECT_LT(num(back, "rms_m"), 1.5 * num(base, "rms_m"));

  const std::string truth = dir + "cl-truth.yaml";
  {
    std::ifstream in(DELTA_CLOSEDLOOP_YAML);
    std::ofstream out(truth);
    std::string line;
    while (std::getline(in, line)) {
      out << line << "\n";
      if (line.rfind("  gravity:", 0) == 0) continue;
      if (line.rfind("    Theta_motor:", 0) == 0)
        out << "  friction: {viscous: [0.5, 0.5, 0.5, 0.002], coulomb: [2.0, 2.0, 2.0, 0.02], smoothing: 0.05}\n";
    }
  }
  const cl::Result fr = one("friction", "--plant-config " + truth, &rc);
  ASSERT_EQ(rc, 0) << slurp(dir + "cl-friction.out");
  EXPECT_EQ(fr.at("plant_config"), truth);
  EXPECT_GT(num(fr, "rms_m"), 2.0 * num(base, "rms_m"));

  for (const char* bad : {"0.2:-1", "0.5:1,0.2:0", "abc", "1:", "0.1:nan"}) {
    one("badsched", std::string("--payload-schedule '") + bad + "'", &rc);
    EXPECT_NE(rc, 0) << bad;
    EXPECT_NE(slurp(dir + "cl-badsched.out").find("--payload-schedule"), std::string::npos) << bad;
  }
  const std::string neg = dir + "cl-neg.yaml";
  {
    std::ifstream in(truth);
    std::ofstream out(neg);
    std::string line;
    while (std::getline(in, line)) {
      const auto at = line.find("coulomb: [2.0, 2.0, 2.0");
      if (at != std::string::npos) line.replace(at, 23, "coulomb: [2.0, -2.0, 2.0");
      out << line << "\n";
    }
  }
  one("negfric", "--plant-config " + neg, &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(slurp(dir + "cl-negfric.out").find("robot.friction.coulomb"), std::string::npos)
      << slurp(dir + "cl-negfric.out");
}

TEST(ClosedLoopBench, ParsePayloadSchedule) {
  const auto v = cl::parse_payload_schedule("0.5:0.5,2:0,3.25:1.5");
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].t, 0.5);
  EXPECT_EQ(v[0].kg, 0.5);
  EXPECT_EQ(v[2].t, 3.25);
  EXPECT_EQ(v[2].kg, 1.5);
  EXPECT_TRUE(cl::parse_payload_schedule("").empty());
  for (const char* bad : {"1", "1:2:3", "-1:0", "1:-0.5", "1:inf", "2:1,1:1", "1:1,1:2", "1:1,", "x:1"})
    EXPECT_THROW(cl::parse_payload_schedule(bad), std::runtime_error) << bad;
}

namespace {

/// The numbers after `key` on the first line that contains it.
std::vector<double> numbers_after(const std::string& text, const std::string& key) {
  std::vector<double> out;
  const auto at = text.find(key);
  if (at == std::string::npos) return out;
  std::istringstream line(text.substr(at + key.size(), text.find('\n', at) - at - key.size()));
  double x = 0.0;
  while (line >> x) out.push_back(x);
  return out;
}

double field(const std::string& text, const std::string& line_key, const std::string& word) {
  const auto at = text.find(line_key);
  if (at == std::string::npos) return NAN;
  const std::string line = text.substr(at, text.find('\n', at) - at);
  const auto w = line.find(word + " ");
  return w == std::string::npos ? NAN : std::strtod(line.c_str() + w + word.size() + 1, nullptr);
}

}  // namespace

// delta-closedloop rt --slices: the node and cyclictest take turns; each tool's maximum is
// the largest of its slice maxima, the node runs every cycle asked for, without allocating.
TEST(ClosedLoopRt, TakesTurnsWithCyclictestAndMergesTheSlices) {
  if (std::system("cyclictest -q -m -t1 --policy=fifo -p 80 -i 1000 -l 5 >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "cyclictest with SCHED_FIFO 80 cannot run here (not installed, or no CAP_SYS_NICE)";
  const std::string dir = ::testing::TempDir();
  const std::string out = dir + "cl-rt.txt";
  const std::string cmd = "cd " + dir + " && " + std::string(DELTA_CLOSEDLOOP) + " rt --config " + DELTA_CLOSEDLOOP_YAML +
                          " --rate 1000 --seconds 2 --plant inertia --priority 80 --cyclictest --slices 4 >" + out +
                          " 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const std::string text = slurp(out);
  EXPECT_NE(text.find("cycles 2000 "), std::string::npos) << text;
  EXPECT_NE(text.find("allocations in the loop 0"), std::string::npos) << text;
  EXPECT_NE(text.find("-l 500 "), std::string::npos) << text;  // 4 cyclictest runs of 500 loops
  EXPECT_NE(text.find("4 times, taking turns"), std::string::npos) << text;
  EXPECT_NE(text.find("states: idle>booting>enabling>running"), std::string::npos) << text;
  const auto node_max = numbers_after(text, "maximum per slice [us]: node");
  const auto ct_max = numbers_after(text, "                  cyclictest");
  ASSERT_EQ(node_max.size(), 4u) << text;
  ASSERT_EQ(ct_max.size(), 4u) << text;
  // The whole run's maximum is the largest slice maximum (printed to 0.1 us, the slices to 1 us).
  EXPECT_NEAR(field(text, "node wake-up latency:", "max"), *std::max_element(node_max.begin(), node_max.end()), 0.51);
  EXPECT_NEAR(field(text, "cyclictest latency:", "max"), *std::max_element(ct_max.begin(), ct_max.end()), 0.51);
  EXPECT_LE(field(text, "cyclictest latency:", "p99"), field(text, "cyclictest latency:", "max"));
}
