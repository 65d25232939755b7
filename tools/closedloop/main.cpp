// delta-closedloop: the closed-loop bench of the controller node.
//
//   delta-closedloop trajectory --out FILE [--period S] [--ramp S] [--duration S] [--lissajous]
//                               [--motion report|pick_place]
//       the report's test trajectory entered from rest or the pick-and-place cycle
//       (closedloop.hpp), as a trajectory CSV
//   delta-closedloop sim --config FILE --name RUN --mode MODE --reduction N --belief KG
//                        [--payload KG] [--ramp S] [--duration S] [--motion report|pick_place]
//                        [--telemetry CSV] [--result FILE]
//       one run in ONE process: the node (producer mode) on a loopback bus, four simulated
//       CiA 402 drives in lock-step and the rigid-body MuJoCo robot on a simulated clock;
//       deterministic, bit for bit; prints the run's figures (key=value)
//   delta-closedloop analyze --telemetry CSV --trajectory CSV --name RUN ... [--capture LOG]
//       the figures of a run from the node's telemetry (and the check of its candump log)
//   delta-closedloop table RESULT...
//       the table over the runs and the issue's ratios (exit 1 if a target is missed)
//   delta-closedloop grid RESULT...
//       the interpolation bench's table (trajectory x rate x drive interpolation: none,
//       velocity FF, CT-FF; exit 1 if a cell is missing or the target is missed)
//   delta-closedloop rt --rate HZ --seconds S [--plant inertia|mujoco] [--cyclictest [--slices N]]
//       the same node loop without a bus, in real time: SCHED_FIFO, absolute-time sleeps,
//       wake-up latency and compute time of Node::cycle, allocations counted
//
// Exit status: 0 fine, 1 a check failed, 2 bad arguments or input.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "closedloop.hpp"
#include "rig.hpp"
#include "delta/canopen/cia301.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/io/loopback.hpp"
#include "delta/node/config.hpp"
#include "delta/node/node.hpp"
#include "delta/node/telemetry.hpp"
#include "delta/rt/alloc_guard.hpp"
#include "delta/rt/loop.hpp"
#include "delta/rt/setup.hpp"
#include "delta/rt/stats.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/enable_options.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/mujoco/delta_plant.hpp"

namespace {

using namespace delta;
namespace cl = delta::closedloop;
using cl::bench_drives;
using cl::BrakedPlant;
using cl::drives_powered;
using control::SupervisorState;

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Replaces the value of the first line that starts with `indent key:` (the per-run
/// lines of config/closedloop/closedloop.yaml; tools/closedloop/make-config.sh does the same).
std::string substitute(const std::string& text, const std::string& prefix, const std::string& value) {
  std::istringstream in(text);
  std::string line, out;
  bool done = false;
  while (std::getline(in, line)) {
    if (!done && line.rfind(prefix, 0) == 0) {
      line = prefix;
      line += ' ';
      line += value;
      done = true;
    }
    out += line + "\n";
  }
  if (!done) throw std::runtime_error("configuration has no line '" + prefix + "'");
  return out;
}

/// Sets every "interpolation: X" of the drives section to VALUE (the bench file carries the
/// key on each drive); refused if there is none to set.
std::string set_interpolation(const std::string& text, const std::string& value) {
  if (value != "linear" && value != "cubic" && value != "hold")
    throw std::runtime_error("--interpolation: '" + value + "' (expected linear, cubic or hold)");
  const std::string key = "interpolation:";
  std::istringstream in(text);
  std::string line, out;
  bool in_drives = false;
  int set = 0;
  while (std::getline(in, line)) {
    if (line.rfind("drives:", 0) == 0) in_drives = true;
    else if (!line.empty() && line[0] != ' ' && line[0] != '#') in_drives = false;
    const auto at = line.find(key);
    if (in_drives && at != std::string::npos && (at == 0 || line[at - 1] == ' ' || line[at - 1] == '{')) {
      auto end = line.find_first_of(",}#", at);
      if (end == std::string::npos) end = line.size();
      std::string edited = line.substr(0, at);
      edited.append(key).append(" ").append(value).append(line, end, std::string::npos);
      line = std::move(edited);
      ++set;
    }
    out += line + "\n";
  }
  if (set == 0) throw std::runtime_error("--interpolation: the configuration's drives carry no 'interpolation:' key");
  return out;
}

/// The plant as the drives see it, recording the crank angles after every substep for the
/// path error between SYNCs (closedloop.hpp, evaluate_continuous).
class RecordingPlant final : public sim::drives::Plant {
 public:
  explicit RecordingPlant(sim::drives::Plant& p) : p_(p) {}
  [[nodiscard]] std::size_t axes() const noexcept override { return p_.axes(); }
  void step(double dt, const double* tau) noexcept override {
    p_.step(dt, tau);
    since_ += dt;
    cl::PlantSample x;
    x.iteration = iteration_;
    x.since_sync = since_;
    for (std::size_t i = 0; i < 3; ++i) x.q[i] = p_.joint(i).q;
    samples_.push_back(x);
  }
  [[nodiscard]] sim::drives::JointState joint(std::size_t a) const noexcept override { return p_.joint(a); }
  bool set_brake(std::size_t axis, bool engaged) noexcept override { return p_.set_brake(axis, engaged); }
  /// The substeps from here on follow SYNC `k`.
  void set_iteration(std::size_t k) noexcept {
    iteration_ = k;
    since_ = 0.0;
  }
  void reserve(std::size_t n) { samples_.reserve(n); }
  [[nodiscard]] const std::vector<cl::PlantSample>& samples() const { return samples_; }

 private:
  sim::drives::Plant& p_;
  std::size_t iteration_ = 0;
  double since_ = 0.0;
  std::vector<cl::PlantSample> samples_;
};

struct RunSpec {
  std::string config = "config/closedloop/closedloop.yaml";
  std::string name = "ct_r0";
  std::string mode = "csp_torque";
  int reduction = 0;
  double belief = 0.5;
  double payload = 0.5;
  double ramp = 1.0;
  double duration = 4.0;
  double drive_rate = 8000.0;
  std::string motion = "report";      ///< the built-in trajectory: report (50)-(52) ramped in, or pick_place
  double bandwidth = 1000.0;          ///< diagnostic: velocity loop bandwidth of the drives [rad/s]
  bool consumer = false;              ///< the node as SYNC consumer behind a lock-step SYNC source
  int lead = 0;                       ///< diagnostic: sample j is the pose lead periods later
  std::string interpolation;          ///< every drive's drives[].interpolation (empty: the file's)
  bool lookahead = true;              ///< control.pose_lookahead
  bool ramp_correction = true;        ///< the controller's torque_ramp_correction
  std::string trajectory;
  std::string trajectory_in;  ///< sim: run this trajectory CSV instead of the built-in one
  std::string plant_config;   ///< sim: the simulated robot's `robot` section (default: --config)
  std::string payload_schedule;  ///< sim: "T:KG,T:KG,...", the true payload from trajectory time T on
  std::string payload_estimation;  ///< sim: control.payload_estimation (empty: the file's)
  std::string telemetry;
  std::string result;
  int lag = 2;
  int q_lead = 0;  ///< analyze: rows by which q_d leads p_d (1: CSP drives interpolating knots)
  sim::drives::EnableOptions enabling;  ///< sim: per-axis brakes, slow enables (default: the whole robot held)
};

node::NodeConfig load_run_config(const RunSpec& s, const std::string& trajectory_path) {
  std::string text = read_text(s.config);
  text = substitute(text, "  reduction:", std::to_string(s.reduction));
  text = substitute(text, "  mode:", s.mode);
  text = substitute(text, "  payload:", fmt::format("{:.17g}", s.belief));
  text = substitute(text, "  file:", "\"" + trajectory_path + "\"");
  if (!s.interpolation.empty()) text = set_interpolation(text, s.interpolation);
  node::NodeConfig cfg = node::read_node_config(config::parse_string(text, s.config));
  cfg.control.pose_lookahead = s.lookahead;
  cfg.control.torque_ramp_correction = s.ramp_correction;
  return cfg;
}

std::string states_text(const std::vector<SupervisorState>& v) {
  std::string s;
  for (const SupervisorState x : v) {
    if (!s.empty()) s += '>';
    s += control::state_name(x);  // appended: a literal + a temporary string trips GCC 12's -O3 -Wrestrict
  }
  return s;
}

/// The state sequence every run must show: boot, enable, run, stop, disable. A trajectory
/// that ends at rest (the pick-and-place cycle) stops in the cycle it ends: Running is
/// followed by Stopped at once.
bool states_ok(const std::vector<SupervisorState>& v) {
  using S = SupervisorState;
  const std::vector<S> moving{S::Idle, S::Booting, S::Enabling, S::Running, S::Stopping, S::Stopped, S::Idle};
  const std::vector<S> at_rest{S::Idle, S::Booting, S::Enabling, S::Running, S::Stopped, S::Idle};
  return v == moving || v == at_rest;
}

/// The built-in bench trajectory `motion` at the configuration's period: the report's test
/// trajectory entered with a ramp, or the pick-and-place cycle of cfg.pose.pick_place (the
/// configuration's pose_input.pick_place section, the defaults without it) from rest.
std::vector<model::CartesianSample> bench_trajectory(const std::string& motion, const node::NodeConfig& cfg,
                                                     double ramp, double duration) {
  const double T = cfg.control.period;
  if (motion == "report") return cl::ramped_test_trajectory(T, ramp, duration);
  if (motion == "pick_place") return cl::pick_place_trajectory(T, cfg.pose.pick_place, duration);
  throw std::runtime_error("--motion: '" + motion + "' (expected report or pick_place)");
}

int cmd_trajectory(const std::string& out, double period, double ramp, double duration, bool liss,
                   const std::string& motion) {
  node::NodeConfig cfg;
  cfg.control.period = period;
  const auto v = liss ? cl::ramped_lissajous(period, ramp, duration) : bench_trajectory(motion, cfg, ramp, duration);
  if (!config::write_trajectory_csv(out, v, true)) throw std::runtime_error(out + ": cannot write");
  std::printf("%s: %zu samples, period %.17g s, ramp %.17g s\n", out.c_str(), v.size(), period, ramp);
  return 0;
}

cl::Result result_of(const RunSpec& s, const cl::Metrics& m) {
  cl::Result r;
  r["name"] = s.name;
  r["mode"] = s.mode;
  r["reduction"] = std::to_string(s.reduction);
  r["belief"] = fmt::format("{}", s.belief);  // shortest text that reads back exactly
  r["payload"] = fmt::format("{}", s.payload);
  r["samples"] = std::to_string(m.samples);
  r["rms_m"] = fmt::format("{:.17g}", m.rms_m);
  r["max_m"] = fmt::format("{:.17g}", m.max_m);
  r["rms_q"] = fmt::format("{:.17g}", m.rms_q);
  r["peak_tau"] = fmt::format("{:.17g}", m.peak_tau);
  r["peak_cmd"] = fmt::format("{:.17g}", m.peak_cmd);
  r["window_s"] = fmt::format("{:.17g}..{:.17g}", m.t_first, m.t_last);
  std::string lags;
  for (double x : m.rms_by_lag) lags += (lags.empty() ? "" : ",") + fmt::format("{:.6g}", x);
  r["rms_by_lag"] = lags;
  r["lag"] = std::to_string(s.lag);
  return r;
}

void write_result(const cl::Result& r, const std::string& path) {
  const std::string text = cl::format_result(r);
  std::fputs(text.c_str(), stdout);
  if (!path.empty()) {
    std::ofstream f(path);
    f << text;
    if (!f) throw std::runtime_error(path + ": cannot write");
  }
}

int cmd_sim(RunSpec s) {
  const node::NodeConfig probe = load_run_config(s, "unused.csv");
  const double T = probe.control.period;
  if (s.trajectory.empty()) s.trajectory = "closedloop-" + s.name + "-trajectory.csv";
  std::vector<model::CartesianSample> traj;
  bool derivatives = true;
  if (s.trajectory_in.empty()) {
    traj = bench_trajectory(s.motion, probe, s.ramp, s.duration + s.lead * T);
  } else {
    config::TrajectoryFile f = cl::read_run_trajectory(s.trajectory_in, T);
    traj = std::move(f.samples);
    derivatives = f.has_derivatives;
  }
  if (traj.size() <= static_cast<std::size_t>(std::max(s.lead, 0)))
    throw std::runtime_error("--lead: the trajectory has only " + std::to_string(traj.size()) + " samples");
  traj.erase(traj.begin(), traj.begin() + s.lead);
  if (!config::write_trajectory_csv(s.trajectory, traj, derivatives))
    throw std::runtime_error(s.trajectory + ": cannot write");
  node::NodeConfig cfg = load_run_config(s, s.trajectory);
  if (!s.payload_estimation.empty()) {
    if (s.payload_estimation == "off") cfg.control.payload_estimation.mode = control::PayloadEstimation::Off;
    else if (s.payload_estimation == "report") cfg.control.payload_estimation.mode = control::PayloadEstimation::Report;
    else if (s.payload_estimation == "adapt") cfg.control.payload_estimation.mode = control::PayloadEstimation::Adapt;
    else throw std::runtime_error("--payload-estimation: off, report or adapt");
  }
  const std::vector<cl::PayloadChange> schedule = cl::parse_payload_schedule(s.payload_schedule);
  // The simulated robot: --plant-config's robot section (friction included), else the
  // controller's own.
  const model::Params truth =
      s.plant_config.empty() ? cfg.robot.params : cl::load_plant_params(s.plant_config);
  // Producer (default): the node sends SYNC on the in-process bus. Consumer: a third port
  // sends SYNC, the drives answer it at once (their TPDOs queue behind the SYNC before the
  // node drains), then the node runs its cycle: the order delta-sync gives on vcan, with
  // the drives as fast as they can be. Both must give the same run.
  cfg.master.sync_producer = !s.consumer;

  std::string err;
  sim::mujoco::DeltaPlantOptions po = cl::plant_options(truth);
  po.payload = s.payload;
  po.initial_pose = traj.front().p;
  po.initial_phi = traj.front().phi;
  auto robot = sim::mujoco::DeltaPlant::create(truth, po, err);
  if (!robot) throw std::runtime_error("plant: " + err);
  BrakedPlant plant(*robot);
  RecordingPlant recorder(plant);

  io::LoopbackBus bus(3, 1024);
  auto params = bench_drives(cfg, truth, s.drive_rate, s.payload, traj.front().p, robot->phi_inertia(), s.bandwidth);
  // The simulated drives are of the kind the configuration names: a hold drive does not
  // interpolate (the node writes no 0x60C0 for it), linear and cubic ones are set at boot.
  for (std::size_t i = 0; i < params.size(); ++i) {
    switch (cfg.control.interpolation[i]) {
      case control::CspInterpolation::Linear: params[i].interpolation = sim::drives::CspInterpolation::Linear; break;
      case control::CspInterpolation::Cubic: params[i].interpolation = sim::drives::CspInterpolation::Cubic; break;
      case control::CspInterpolation::Hold: params[i].interpolation = sim::drives::CspInterpolation::Hold; break;
    }
  }
  if (const std::string e = sim::drives::apply_enable_options(s.enabling, params.data(), params.size()); !e.empty())
    throw std::runtime_error(e);
  sim::drives::DriveSet set(bus.port(1), recorder, params.data(), 4, sim::drives::Advance::LockStep);
  recorder.reserve((traj.size() + 200) * set.substeps_per_cycle());
  node::TelemetryRing ring(64);
  auto nd = std::make_unique<node::Node>(cfg, bus.port(0), nullptr, &ring);
  if (!nd->configure(err)) throw std::runtime_error("node: " + err);

  const auto period = static_cast<std::uint64_t>(cfg.master.cycle_period_ns);
  std::uint64_t t = 1'000'000'000;
  set.start(static_cast<std::int64_t>(t));
  std::vector<SupervisorState> states{nd->state()};
  std::vector<node::TelemetryRecord> rec;
  std::vector<std::size_t> rec_iteration;  // the loop iteration of each record
  rec.reserve(traj.size() + 4096);
  nd->request(node::kRequestStart);
  bool shutdown_sent = false;
  std::uint64_t missed_cycles = 0;  // consumer: SYNCs the node did not run a cycle on
  const std::size_t max_cycles = traj.size() + 20000;
  std::size_t k = 0;
  std::size_t next_change = 0;      // schedule entries applied so far
  std::int64_t first_running = -1;  // cycle of the first Running state
  for (; k < max_cycles; ++k) {
    // the whole robot held until every drive is powered, unless each axis has its own brake
    plant.hold(!s.enabling.axis_brakes && !drives_powered(set));
    // The payload schedule on trajectory time: seconds since the first running cycle.
    if (first_running >= 0) {
      const double t_traj = static_cast<double>(static_cast<std::int64_t>(k) - first_running) * T;
      while (next_change < schedule.size() && t_traj >= schedule[next_change].t - 1e-9 * T) {
        robot->set_payload(schedule[next_change].kg);
        ++next_change;
      }
    }
    node::CycleReport r;
    if (s.consumer) {
      bus.port(2).send(canopen::make_sync());
      set.poll(static_cast<std::int64_t>(t));
      r = nd->cycle(t);
      if (!r.control_cycle) ++missed_cycles;
    } else {
      r = nd->cycle(t);
      recorder.set_iteration(k);
      set.poll(static_cast<std::int64_t>(t));
    }
    std::array<canopen::CanFrame, 64> sink_rx{};  // the SYNC port reads nothing: keep its queue empty
    while (bus.port(2).receive(sink_rx.data(), sink_rx.size()) == sink_rx.size()) {
    }
    node::TelemetryRecord x;
    while (ring.pop(x)) {
      rec.push_back(x);
      rec_iteration.push_back(k);
    }
    if (r.state != states.back()) states.push_back(r.state);
    if (first_running < 0 && r.state == SupervisorState::Running) first_running = static_cast<std::int64_t>(k);
    t += period;
    if (r.state == SupervisorState::Fault) break;
    if (r.state == SupervisorState::Stopped && !shutdown_sent) {
      nd->request(node::kRequestShutdown);
      shutdown_sent = true;
    }
    if (shutdown_sent && r.state == SupervisorState::Idle) break;
  }
  if (robot->status() != sim::mujoco::PlantStatus::Ok)
    throw std::runtime_error(std::string("plant: ") + sim::mujoco::describe(robot->status()));
  if (s.telemetry.empty()) s.telemetry = "closedloop-" + s.name + "-telemetry.csv";
  {
    std::FILE* f = std::fopen(s.telemetry.c_str(), "w");
    if (f == nullptr) throw std::runtime_error(s.telemetry + ": cannot write");
    std::fprintf(f, "%s\n", node::telemetry_csv_header());
    for (const auto& x : rec) node::write_telemetry_csv(f, x, rec.front().t_ns);
    std::fclose(f);
  }
  const std::vector<cl::Row> rows = cl::read_telemetry(s.telemetry);
  const cl::Metrics m =
      cl::evaluate(rows, traj, s.ramp, s.lag, static_cast<int>(control::knot_lead_cycles(cfg.control, 0)));
  cl::Result res = result_of(s, m);
  res["payload_estimation"] = control::payload_estimation_name(cfg.control.payload_estimation.mode);
  if (!schedule.empty() && cfg.control.payload_estimation.mode != control::PayloadEstimation::Off) {
    const auto follow = cl::payload_follow(rows, cl::row_times(rows, traj), traj, schedule);
    for (std::size_t i = 0; i < follow.size(); ++i) {
      const std::string n = std::to_string(i + 1);
      res["payload_change" + n] = fmt::format("{}:{}", follow[i].t, follow[i].kg);
      res["payload_motion" + n + "_s"] = fmt::format("{:.6g}", follow[i].motion_s);
      res["payload_settle" + n + "_s"] = fmt::format("{:.6g}", follow[i].settle_s);
      res["payload_end_err" + n + "_kg"] = fmt::format("{:.6g}", follow[i].end_err_kg);
    }
  }
  if (!s.consumer) {  // between the SYNCs too (the alignment is the producer's order)
    const cl::ContinuousMetrics c =
        cl::evaluate_continuous(cfg.robot.params, rows, rec_iteration, recorder.samples(), traj, T, s.ramp);
    res["rms_cont_m"] = fmt::format("{:.17g}", c.rms_m);
    res["max_cont_m"] = fmt::format("{:.17g}", c.max_m);
    res["substeps"] = std::to_string(c.samples);
  }
  res["period_s"] = fmt::format("{:g}", T);
  res["bus"] = cfg.master.fd ? "fd" : "classic";
  res["states"] = states_text(states);
  res["cycles"] = std::to_string(k);
  res["constraint_drift_m"] = fmt::format("{:.3g}", robot->constraint_drift());
  res["where"] = "in-process";
  res["interpolation"] = control::interpolation_name(cfg.control.interpolation[0]);  // in effect
  res["drives"] = s.interpolation.empty() ? res["interpolation"] : s.interpolation;   // as configured
  res["lookahead"] = cfg.control.pose_lookahead ? "1" : "0";
  res["ramp_correction"] = cfg.control.torque_ramp_correction ? "1" : "0";
  res["sync"] = s.consumer ? "consumer" : "producer";
  if (s.consumer) res["syncs_without_cycle"] = std::to_string(missed_cycles);
  res["lead"] = std::to_string(s.lead);
  res["motion"] = s.motion;
  res["velocity_bandwidth"] = fmt::format("{:g}", s.bandwidth);
  if (!s.trajectory_in.empty()) res["trajectory_in"] = s.trajectory_in;
  if (!s.plant_config.empty()) res["plant_config"] = s.plant_config;
  if (!schedule.empty()) {
    res["payload_schedule"] = s.payload_schedule;
    res["payload_changes_applied"] = std::to_string(next_change);
  }
  write_result(res, s.result);
  if (!states_ok(states)) {
    std::fprintf(stderr, "delta-closedloop: %s: state sequence %s\n", s.name.c_str(), states_text(states).c_str());
    return 1;
  }
  return 0;
}

int cmd_analyze(const RunSpec& s, const std::string& capture, const std::string& states) {
  const auto traj = config::read_trajectory_csv(s.trajectory).samples;
  const cl::Metrics m = cl::evaluate(cl::read_telemetry(s.telemetry), traj, s.ramp, s.lag, s.q_lead);
  cl::Result res = result_of(s, m);
  res["where"] = "vcan";
  if (!states.empty()) res["states"] = states;
  int rc = 0;
  if (!capture.empty()) {
    cl::CaptureLimits lim;
    lim.cst = s.mode.rfind("cst", 0) == 0;
    const cl::CaptureCheck c = cl::check_capture(capture, lim);
    res["capture_frames"] = std::to_string(c.frames);
    res["capture_syncs"] = std::to_string(c.syncs);
    res["capture_rpdos"] = std::to_string(c.rpdos);
    res["capture_tpdos"] = std::to_string(c.tpdos);
    res["capture_error_frames"] = std::to_string(c.error_frames);
    res["capture_setpoints_after_stop"] = std::to_string(c.setpoints_after_stop);
    res["capture_out_of_limits"] = std::to_string(c.out_of_limits);
    res["capture_enabled_seen"] = c.enabled_seen ? "1" : "0";
    res["capture_disabled_at_end"] = c.disabled_at_end ? "1" : "0";
    for (const auto& p : c.problems) std::fprintf(stderr, "capture: %s\n", p.c_str());
    if (c.setpoints_after_stop != 0 || c.out_of_limits != 0 || !c.enabled_seen || !c.disabled_at_end ||
        c.error_frames != 0)
      rc = 1;
  }
  write_result(res, s.result);
  return rc;
}

int cmd_table(const std::vector<std::string>& files, const std::string& out, bool grid) {
  std::vector<cl::Result> runs;
  runs.reserve(files.size());
  for (const auto& f : files) runs.push_back(cl::parse_result(read_text(f)));
  const cl::Table t = grid ? cl::make_grid(runs) : cl::make_table(runs);
  std::fputs(t.text.c_str(), stdout);
  if (!out.empty()) {
    std::ofstream f(out);
    f << t.text;
  }
  return t.ok ? 0 : 1;
}

// ---------------------------------------------------------------- real time

struct RtSpec {
  std::string config = "config/closedloop/closedloop.yaml";
  double rate = 1000.0;
  double seconds = 10.0;
  std::string plant = "mujoco";
  int priority = 80;
  int cpu = -1;
  bool cyclictest = false;
  int slices = 1;
  std::string cyclictest_exe = "cyclictest";
};

std::string summary_us(const rt::Summary& s) {
  return fmt::format("p50 {:.1f}  p99 {:.1f}  p99.9 {:.1f}  max {:.1f} us", 1e-3 * static_cast<double>(s.p50),
                     1e-3 * static_cast<double>(s.p99), 1e-3 * static_cast<double>(s.p999),
                     1e-3 * static_cast<double>(s.max));
}

/// cyclictest's 1 us histogram, merged over the slices it ran in.
struct CyclictestHist {
  std::vector<std::uint64_t> counts;  ///< counts[us]
  std::uint64_t count = 0;            ///< samples in the histogram plus its overflows
  std::int64_t max_ns = -1;
  std::vector<std::int64_t> slice_max_ns;

  rt::Summary summary() const {
    rt::Summary out;
    auto q = [&](double p) {
      const auto rank = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(count)));
      std::uint64_t seen = 0;
      for (std::size_t i = 0; i < counts.size(); ++i) {
        seen += counts[i];
        if (seen >= rank) return static_cast<std::int64_t>(i) * 1000;
      }
      return max_ns;  // in the overflow: the maximum does not understate it
    };
    out.count = count;
    out.p50 = q(0.5);
    out.p90 = q(0.9);
    out.p99 = q(0.99);
    out.p999 = q(0.999);
    out.max = max_ns;
    return out;
  }
};

/// cyclictest (rt-tests) with the same priority, CPU and interval for `loops` cycles; its
/// histogram is added to `h`.
bool run_cyclictest(const RtSpec& s, std::uint64_t loops, CyclictestHist& h, std::string& cmd) {
  const auto interval_us = static_cast<long>(std::llround(1e6 / s.rate));
  cmd = fmt::format("{} -q -m -t1 --policy=fifo -p {} -i {} -l {} -h 5000", s.cyclictest_exe, s.priority, interval_us,
                    static_cast<unsigned long long>(loops));
  if (s.cpu >= 0) cmd += fmt::format(" -a {}", s.cpu);
  std::FILE* f = ::popen((cmd + " 2>&1").c_str(), "r");
  if (f == nullptr) return false;
  std::uint64_t count = 0;
  long max_us = -1;
  char line[512];
  while (std::fgets(line, sizeof line, f) != nullptr) {
    long us = 0;
    unsigned long long n = 0;
    if (line[0] != '#' && std::sscanf(line, "%ld %llu", &us, &n) == 2 && us >= 0 && us < 100000) {
      if (h.counts.size() <= static_cast<std::size_t>(us)) h.counts.resize(static_cast<std::size_t>(us) + 1, 0);
      h.counts[static_cast<std::size_t>(us)] += n;
      count += n;
    } else if (std::sscanf(line, "# Histogram Overflows: %llu", &n) == 1) {
      count += n;
    } else if (std::sscanf(line, "# Max Latencies: %ld", &us) == 1) {
      max_us = us;
    }
  }
  if (::pclose(f) != 0 || count == 0 || max_us < 0) return false;
  h.count += count;
  h.max_ns = std::max(h.max_ns, static_cast<std::int64_t>(max_us) * 1000);
  h.slice_max_ns.push_back(static_cast<std::int64_t>(max_us) * 1000);
  return true;
}

/// Time the hypervisor ran something else while this (virtual) CPU wanted to run: the
/// "steal" column of /proc/stat for `cpu` (all CPUs when cpu < 0), in nanoseconds.
std::int64_t steal_ns(int cpu) {
  std::FILE* f = std::fopen("/proc/stat", "r");
  if (f == nullptr) return 0;
  const std::string want = cpu < 0 ? "cpu" : fmt::format("cpu{}", cpu);
  char line[512];
  std::int64_t out = 0;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    char name[32];
    unsigned long long v[8] = {};
    if (std::sscanf(line, "%31s %llu %llu %llu %llu %llu %llu %llu %llu", name, &v[0], &v[1], &v[2], &v[3], &v[4],
                    &v[5], &v[6], &v[7]) == 9 &&
        want == name) {
      out = static_cast<std::int64_t>(v[7]) * (1'000'000'000 / ::sysconf(_SC_CLK_TCK));
      break;
    }
  }
  std::fclose(f);
  return out;
}

double median_ms(std::vector<std::int64_t> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  const double m = n % 2 == 1 ? static_cast<double>(v[n / 2]) : 0.5 * static_cast<double>(v[n / 2 - 1] + v[n / 2]);
  return 1e-6 * m;
}

std::string list_us(const std::vector<std::int64_t>& v) {
  std::string out;
  for (auto x : v) out += fmt::format("{}{:.0f}", out.empty() ? "" : " ", 1e-3 * static_cast<double>(x));
  return out;
}

int cmd_rt(const RtSpec& s) {
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / s.rate));
  const double T = 1e-9 * static_cast<double>(period_ns);
  const auto cycles = static_cast<std::uint64_t>(std::llround(s.seconds * s.rate));
  const double ramp = 1.0;
  // A path that keeps moving for the whole run (the test trajectory lasts 10 s).
  const std::string traj_path = fmt::format("closedloop-rt-{}hz-trajectory.csv", static_cast<long>(s.rate));
  const auto traj = cl::ramped_lissajous(T, ramp, s.seconds + 2.0);
  if (!config::write_trajectory_csv(traj_path, traj, true)) throw std::runtime_error(traj_path + ": cannot write");
  RunSpec run;
  run.config = s.config;
  run.mode = "csp_torque";
  node::NodeConfig cfg = load_run_config(run, traj_path);
  // No bus here (loopback): the bus budget of a real CAN bus does not apply; the period
  // and the cycle counts derived from it are set for the rate.
  const double scale = 1e-9 * static_cast<double>(cfg.master.cycle_period_ns) / T;
  cfg.master.sync_producer = true;
  cfg.master.cycle_period_ns = period_ns;
  cfg.master.bus_load_ceiling = 1e9;
  cfg.control.period = T;
  cfg.control.boot_timeout_cycles = static_cast<std::uint32_t>(cfg.control.boot_timeout_cycles * scale);
  cfg.control.enable_timeout_cycles = static_cast<std::uint32_t>(cfg.control.enable_timeout_cycles * scale);

  std::string err;
  std::unique_ptr<sim::drives::Plant> inner;
  std::unique_ptr<sim::mujoco::DeltaPlant> robot;
  std::array<sim::drives::InertiaAxis, 4> ax{};
  if (s.plant == "mujoco") {
    sim::mujoco::DeltaPlantOptions po;
    po.payload = 0.5;
    po.initial_pose = traj.front().p;
    robot = sim::mujoco::DeltaPlant::create(cfg.robot.params, po, err);
    if (!robot) throw std::runtime_error("plant: " + err);
  } else {
    model::KinData kd;
    if (!model::inverse_kinematics(cfg.robot.params, traj.front().p, kd).ok()) throw std::runtime_error("start pose");
    for (std::size_t i = 0; i < 4; ++i) {
      ax[i].inertia = i < 3 ? 0.05 : 0.001;
      ax[i].q0 = i < 3 ? kd.q[static_cast<Eigen::Index>(i)] : 0.0;
    }
    inner = std::make_unique<sim::drives::InertiaPlant>(ax.data(), 4);
  }
  BrakedPlant plant(robot ? static_cast<sim::drives::Plant&>(*robot) : *inner);
  // Drive loops at twice the control rate: the in-process drives share the thread.
  io::LoopbackBus bus(2, 1024);
  auto params = bench_drives(cfg, 2.0 * s.rate, 0.5, traj.front().p, robot ? robot->phi_inertia() : 0.001);
  sim::drives::DriveSet set(bus.port(1), plant, params.data(), 4, sim::drives::Advance::LockStep);
  auto nd = std::make_unique<node::Node>(cfg, bus.port(0));
  if (!nd->configure(err)) throw std::runtime_error("node: " + err);

  rt::RtConfig rc;
  rc.priority = s.priority;
  if (s.cpu >= 0) rc.cpus = {s.cpu};
  rt::RtReport rep;
  rt::apply_process_setup(rc, rep);
  auto stats = std::make_unique<rt::CycleStats>();
  auto node_compute = std::make_unique<rt::Histogram>();
  std::uint64_t allocations = 0, running_cycles = 0, faults = 0;
  std::vector<SupervisorState> states;
  states.reserve(64);
  // --slices N: the node and cyclictest take turns, N slices each of seconds/N, so both meet
  // the same stretches of the machine's load (one after the other they meet different ones).
  // The node and the drives see a continuous time (the real time less the pauses), so the
  // pauses look to them like nothing happened; the latency is always against the real deadline.
  const int slices = s.cyclictest ? std::max(1, s.slices) : 1;
  const std::uint64_t per_slice = cycles / static_cast<std::uint64_t>(slices);
  std::int64_t virt_next = 0;  // the node's time of its next cycle
  std::vector<std::int64_t> node_slice_max, node_slice_steal, ct_slice_steal;
  std::int64_t node_steal = 0, ct_steal = 0;
  CyclictestHist ctl;
  std::string ct_cmd;
  bool ct_ok = true;
  for (int slice = 0; slice < slices; ++slice) {
    const std::uint64_t n = slice + 1 < slices ? per_slice : cycles - per_slice * static_cast<std::uint64_t>(slices - 1);
    std::int64_t slice_max = 0;
    const std::int64_t steal0 = steal_ns(s.cpu);
    std::thread th([&] {
      rt::apply_thread_setup(rc, rep);
      rt::PeriodicClock clock(period_ns);
      std::atomic<bool> on{true};
      rt::LoopOptions opt;
      opt.max_cycles = n;
      if (slice == 0) {
        const std::int64_t t0 = rt::now_ns();
        set.start(t0);
        virt_next = t0 + period_ns;
        nd->request(node::kRequestStart);
        states.push_back(nd->state());
      }
      {
        rt::NoAllocScope guard;
        rt::run_periodic(clock, *stats, on, opt, [&](const rt::CycleTiming& ct) {
          const std::int64_t v = virt_next;
          virt_next += period_ns;
          slice_max = std::max(slice_max, ct.latency_ns);
          const std::int64_t a = rt::now_ns();
          const node::CycleReport r = nd->cycle(static_cast<std::uint64_t>(v), ct.latency_ns);
          node_compute->record(rt::now_ns() - a);
          plant.hold(!drives_powered(set));
          set.poll(v);
          if (r.state == SupervisorState::Running) ++running_cycles;
          if (r.state == SupervisorState::Fault) ++faults;
          if (r.state != states.back() && states.size() < states.capacity()) states.push_back(r.state);
        });
        allocations += guard.allocations() + guard.frees();
      }
    });
    th.join();
    node_slice_steal.push_back(steal_ns(s.cpu) - steal0);
    node_steal += node_slice_steal.back();
    node_slice_max.push_back(slice_max);
    if (s.cyclictest && ct_ok) {
      const std::int64_t c0 = steal_ns(s.cpu);
      ct_ok = run_cyclictest(s, n, ctl, ct_cmd);
      ct_slice_steal.push_back(steal_ns(s.cpu) - c0);
      ct_steal += ct_slice_steal.back();
    }
    if (slices > 1) std::fprintf(stderr, "slice %d/%d done\n", slice + 1, slices);
  }
  rt::StatsSnapshot snap;
  stats->snapshot(snap);
  const rt::Summary lat = snap.latency.summary();
  const rt::Summary whole = snap.compute.summary();
  const rt::Summary nc = node_compute->summary();
  std::printf("rate %.0f Hz, %.0f s, plant %s, priority %d%s, cycles %llu (running %llu), faults %llu\n", s.rate,
              s.seconds, s.plant.c_str(), rep.priority, rep.fifo ? " SCHED_FIFO" : " (no SCHED_FIFO)",
              static_cast<unsigned long long>(snap.cycles), static_cast<unsigned long long>(running_cycles),
              static_cast<unsigned long long>(faults));
  std::printf("states: %s\n", states_text(states).c_str());
  std::printf("node wake-up latency:        %s\n", summary_us(lat).c_str());
  std::printf("node compute (Node::cycle):  %s\n", summary_us(nc).c_str());
  std::printf("cycle work (node + drives):  %s\n", summary_us(whole).c_str());
  std::printf("overruns %llu, missed deadlines %llu, allocations in the loop %llu\n",
              static_cast<unsigned long long>(snap.overruns), static_cast<unsigned long long>(snap.missed),
              static_cast<unsigned long long>(allocations));
  int rcode = 0;
  if (s.cyclictest) {
    if (ct_ok) {
      const rt::Summary cs = ctl.summary();
      std::printf("cyclictest latency:          %s\n  (%s%s)\n", summary_us(cs).c_str(), ct_cmd.c_str(),
                  slices > 1 ? fmt::format(", {} times, taking turns with the node", slices).c_str() : "");
      std::printf("ratio node/cyclictest: p99 %.2f, max %.2f\n",
                  cs.p99 > 0 ? static_cast<double>(lat.p99) / static_cast<double>(cs.p99) : 0.0,
                  cs.max > 0 ? static_cast<double>(lat.max) / static_cast<double>(cs.max) : 0.0);
      std::printf("steal time on the CPU (hypervisor): node %.1f ms, cyclictest %.1f ms\n", 1e-6 * static_cast<double>(node_steal),
                  1e-6 * static_cast<double>(ct_steal));
      if (slices > 1) {
        std::printf("maximum per slice [us]: node %s\n", list_us(node_slice_max).c_str());
        std::printf("                  cyclictest %s\n", list_us(ctl.slice_max_ns).c_str());
        const double mn = median_ms(node_slice_max), mc = median_ms(ctl.slice_max_ns);
        std::printf("median of the slice maxima: node %.1f us, cyclictest %.1f us, ratio %.2f\n", 1e3 * mn, 1e3 * mc,
                    mc > 0 ? mn / mc : 0.0);
        // The kernel reports steal in 10 ms ticks: a slice with none recorded had less than
        // that stolen, a slice with some lost its CPU to the host for at least that long.
        std::int64_t node_clean = 0, ct_clean = 0;
        int node_n = 0, ct_n = 0;
        for (std::size_t i = 0; i < node_slice_max.size(); ++i)
          if (node_slice_steal[i] == 0) node_clean = std::max(node_clean, node_slice_max[i]), ++node_n;
        for (std::size_t i = 0; i < ctl.slice_max_ns.size() && i < ct_slice_steal.size(); ++i)
          if (ct_slice_steal[i] == 0) ct_clean = std::max(ct_clean, ctl.slice_max_ns[i]), ++ct_n;
        std::printf("maximum over the slices without steal: node %.1f us (%d slices), cyclictest %.1f us (%d), ratio %.2f\n",
                    1e-3 * static_cast<double>(node_clean), node_n, 1e-3 * static_cast<double>(ct_clean), ct_n,
                    ct_clean > 0 ? static_cast<double>(node_clean) / static_cast<double>(ct_clean) : 0.0);
      }
    } else {
      std::printf("cyclictest failed: %s\n", ct_cmd.c_str());
      rcode = 1;
    }
  }
  if (allocations != 0) rcode = 1;
  return rcode;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"delta-closedloop: the closed-loop bench of the controller node"};
  app.require_subcommand(1);
  RunSpec run;
  auto add_run = [&](CLI::App* c) {
    c->add_option("--config", run.config, "bench configuration (config/closedloop/closedloop.yaml)")->capture_default_str();
    c->add_option("--name", run.name, "run name (none, velocity, ct_r0..3, cst_ct, ct_belief)")->capture_default_str();
    c->add_option("--mode", run.mode, "control.mode")->capture_default_str();
    c->add_option("--reduction", run.reduction, "model.reduction 0..3")->capture_default_str();
    c->add_option("--belief", run.belief, "the controller's payload belief [kg]")->capture_default_str();
    c->add_option("--payload", run.payload, "the simulated robot's true payload [kg]")->capture_default_str();
    c->add_option("--ramp", run.ramp, "ramp-in from rest [s] (report; pick_place starts at rest); the window starts here")
        ->capture_default_str();
    c->add_option("--motion", run.motion, "built-in trajectory: report (50)-(52) or pick_place (pose_input.pick_place)")
        ->capture_default_str();
    c->add_option("--duration", run.duration, "trajectory length including the ramp [s]")->capture_default_str();
    c->add_option("--lag", run.lag, "rows between a desired pose and the feedback of its instant")->capture_default_str();
    c->add_option("--trajectory", run.trajectory, "trajectory CSV (written by sim, read by analyze)");
    c->add_option("--telemetry", run.telemetry, "telemetry CSV (written by sim, read by analyze)");
    c->add_option("--result", run.result, "write the figures (key=value) here");
  };
  auto* traj = app.add_subcommand("trajectory", "write the ramped-in test trajectory");
  std::string out;
  double period = 0.004, ramp = 1.0, duration = 4.0;
  bool liss = false;
  traj->add_option("--out", out, "CSV to write")->required();
  traj->add_option("--period", period, "[s]")->capture_default_str();
  traj->add_option("--ramp", ramp, "[s]")->capture_default_str();
  traj->add_option("--duration", duration, "[s] including the ramp")->capture_default_str();
  traj->add_flag("--lissajous", liss, "the long Lissajous path instead");
  std::string motion = "report";
  traj->add_option("--motion", motion, "report (50)-(52) ramped in, or pick_place (the default cycle)")
      ->capture_default_str();
  auto* sim = app.add_subcommand("sim", "one run in one process (loopback bus, lock-step, MuJoCo robot)");
  add_run(sim);
  sim->add_option("--drive-rate", run.drive_rate, "drive loop and plant substep rate [Hz]")->capture_default_str();
  sim->add_flag("--consumer", run.consumer, "the node as SYNC consumer (lock-step SYNC source, drives answer first)");
  sim->add_flag("--axis-brakes", run.enabling.axis_brakes,
                "a holding brake on each drive's axis, released at that drive's enable (else the whole robot is held)");
  sim->add_option("--enable-delay", run.enabling.enable_delay, "N:MS drive N enables MS ms after the command");
  sim->add_option("--brake-release", run.enabling.brake_release,
                  "N:MS with --axis-brakes: drive N's brake releases MS ms after its enable");
  sim->add_option("--interpolation", run.interpolation,
                  "every drive's drives[].interpolation: linear, cubic or hold (default: the file's); the simulated "
                  "drives are of that kind");
  sim->add_flag("--no-lookahead", [&](std::int64_t) { run.lookahead = false; },
                "diagnostic: control.pose_lookahead false (advance the pose as for a stream from the bus)");
  sim->add_flag("--no-ramp-correction", [&](std::int64_t) { run.ramp_correction = false; },
                "diagnostic: cubic drives' torque knots at tau(t), not lowered by tau'' T^2 / 12");
  sim->add_option("--velocity-bandwidth", run.bandwidth, "diagnostic: drives' velocity loop kv = bandwidth J / G^2 [rad/s]")
      ->capture_default_str();
  sim->add_option("--lead", run.lead, "diagnostic: the node's targets this many periods later")->capture_default_str();
  sim->add_option("--trajectory-in", run.trajectory_in,
                  "run this trajectory CSV (pose-input format, with or without derivatives, sampled at the "
                  "control period) instead of the built-in one; the path-error window starts at --ramp")
      ->excludes(sim->get_option("--motion"));
  sim->add_option("--plant-config", run.plant_config,
                  "the simulated robot (MuJoCo plant and the drives' loads) takes the robot section of this "
                  "YAML file, friction included; the controller keeps --config's (default: --config)");
  sim->add_option("--payload-estimation", run.payload_estimation,
                  "control.payload_estimation for this run: off, report or adapt (default: the configuration's)");
  sim->add_option("--payload-schedule", run.payload_schedule,
                  "\"T:KG,T:KG,...\": the simulated robot's payload becomes KG at trajectory time T [s since the "
                  "first running cycle]; --payload is the payload before the first change");
  auto* an = app.add_subcommand("analyze", "figures of a run from its telemetry and candump log");
  add_run(an);
  std::string capture, states;
  an->add_option("--capture", capture, "candump -L log of the run");
  an->add_option("--states", states, "state sequence seen (recorded as is)");
  an->add_option("--q-lead", run.q_lead, "rows by which q_d leads p_d (1: CSP drives interpolating between knots)")
      ->capture_default_str();
  auto* tab = app.add_subcommand("table", "table over the runs and the ratios");
  std::vector<std::string> files;
  tab->add_option("results", files, "result files")->required();
  tab->add_option("--out", out, "also write the table here");
  auto* grid = app.add_subcommand("grid", "the interpolation bench's table: trajectory x rate x drive interpolation");
  grid->add_option("results", files, "result files")->required();
  grid->add_option("--out", out, "also write the table here");
  auto* rtc = app.add_subcommand("rt", "the node loop without a bus in real time, beside cyclictest");
  RtSpec rs;
  rtc->add_option("--config", rs.config, "bench configuration")->capture_default_str();
  rtc->add_option("--rate", rs.rate, "[Hz]")->capture_default_str();
  rtc->add_option("--seconds", rs.seconds, "[s]")->capture_default_str();
  rtc->add_option("--plant", rs.plant, "mujoco or inertia")->capture_default_str();
  rtc->add_option("--priority", rs.priority, "SCHED_FIFO priority (0: none)")->capture_default_str();
  rtc->add_option("--cpu", rs.cpu, "CPU of the loop and of cyclictest (-1: any)")->capture_default_str();
  rtc->add_flag("--cyclictest", rs.cyclictest, "run cyclictest with the same settings right after");
  rtc->add_option("--slices", rs.slices,
                  "with --cyclictest: take turns with cyclictest in this many slices of seconds/N each")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  CLI11_PARSE(app, argc, argv);
  try {
    if (traj->parsed()) return cmd_trajectory(out, period, ramp, duration, liss, motion);
    if (sim->parsed()) return cmd_sim(run);
    if (an->parsed()) return cmd_analyze(run, capture, states);
    if (tab->parsed()) return cmd_table(files, out, false);
    if (grid->parsed()) return cmd_table(files, out, true);
    if (rtc->parsed()) return cmd_rt(rs);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "delta-closedloop: %s\n", e.what());
    return 2;
  }
  return 2;
}
