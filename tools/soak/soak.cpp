// delta-soak: the controller node replaying a trajectory pass after pass for a long
// time in ONE process, with its resources sampled, and the checks of a soak.
//
//   delta-soak --seconds S --sample N --out DIR [--config FILE] [--duration S] [--ramp S]
//              [--warmup-fraction F] [--rss-bound-kib K]
//
// The set-up is the closed-loop bench's (tools/closedloop, delta-closedloop sim): ONE node
// (producer mode, the daemon's Node class, configured once and kept for the whole run) on
// a loopback bus, four simulated CiA 402 drives in lock-step and the rigid MuJoCo robot
// on a simulated clock. A pass is one full operator cycle over the ramped-in test
// trajectory: start (NMT reset, SDO configuration, enable), follow the trajectory,
// controlled stop, shutdown, back to idle. Between passes the robot is put back at the
// start pose at rest (DeltaPlant::set_state) and a fresh drive set powers on (boot-up
// frames), as after a power cycle of the drives; the node, its bus, its telemetry ring
// and its buffers stay. The simulated clock runs on across passes.
//
// Every `--sample` seconds of wall time (and at the end) one row: wall time, passes,
// resident set size (VmRSS, KiB), open file descriptors (/proc/self/fd), the node's
// overrun counters (SYNC overruns + frames the node could not send + telemetry records
// dropped + substeps the drive set skipped) and the last pass's RMS path error.
// At the end it checks:
//   - memory: max RSS after the warm-up (the first --warmup-fraction of the samples,
//     at least two) minus the RSS at the end of the warm-up <= --rss-bound-kib;
//   - fds: the same count in every sample after the warm-up;
//   - overruns: zero growth after the warm-up (lock-step: there are none at all);
//   - tracking: every pass's figures (RMS and maximum path error, RMS crank error,
//     cycle count) identical, bit for bit, to the first pass's; every pass's state
//     sequence idle > booting > enabling > running > stopping > stopped > idle.
// Writes DIR/samples.tsv, DIR/passes.tsv and DIR/soak.tsv (one summary row for
// RELIABILITY.md), prints the sample table. Exit status 0 if every check holds, 1 if one
// failed, 2 on bad arguments or set-up. Units: SI; path errors in metres.
#include <CLI/CLI.hpp>
#include <dirent.h>
#include <unistd.h>

#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "closedloop.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/io/loopback.hpp"
#include "delta/node/config.hpp"
#include "delta/node/node.hpp"
#include "delta/node/status.hpp"
#include "delta/node/telemetry.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/mujoco/delta_plant.hpp"

namespace {

using namespace delta;
namespace cl = delta::closedloop;
using control::SupervisorState;

struct Options {
  std::string config = std::string(DELTA_SOURCE_DIR) + "/config/closedloop/closedloop.yaml";
  std::string out = "soak";
  double seconds = 1800.0;         ///< wall time to run [s]
  double sample = 30.0;            ///< wall time between samples [s]
  double duration = 2.0;           ///< trajectory length including the ramp [s]
  double ramp = 0.5;               ///< ramp-in from rest [s]; the window of the figures starts here
  double payload = 0.5;            ///< the simulated robot's payload and the model's belief [kg]
  double drive_rate = 4000.0;      ///< drive loop and plant substep rate [Hz]
  double warmup_fraction = 0.1;    ///< share of the samples that is warm-up
  double rss_bound_kib = 1024.0;   ///< allowed RSS growth after the warm-up [KiB]
};

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Replaces the value of the first line starting with `prefix` (the bench's per-run lines).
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

/// Resident set size [KiB] from /proc/self/status (VmRSS), -1 if unreadable.
long rss_kib() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return -1;
  char line[256];
  long kib = -1;
  while (std::fgets(line, sizeof line, f) != nullptr)
    if (std::sscanf(line, "VmRSS: %ld kB", &kib) == 1) break;
  std::fclose(f);
  return kib;
}

/// Open file descriptors of this process (entries of /proc/self/fd, without the one
/// opendir itself holds), -1 if unreadable.
long fd_count() {
  DIR* d = ::opendir("/proc/self/fd");
  if (d == nullptr) return -1;
  long n = 0;
  while (const dirent* e = ::readdir(d))
    if (e->d_name[0] != '.') ++n;
  ::closedir(d);
  return n - 1;
}

/// The drives as the bench sets them up (delta-closedloop bench_drives): units and rated
/// torque from the node's configuration, velocity loop gain kv = 1000 J / G^2 (motor
/// side) with J the diagonal of the mass matrix at the start pose, J_phi for the fourth axis.
std::array<sim::drives::DriveParams, 4> drive_params(const node::NodeConfig& cfg, double rate_hz, double payload,
                                                     const model::Vec3& p0, double J_phi) {
  const model::Params& P = cfg.robot.params;
  model::KinData kd;
  model::Mat3 M;
  model::Vec3 h;
  const bool ok = model::inverse_kinematics(P, p0, kd).ok() &&
                  model::differential_kinematics(P, model::Vec3::Zero(), model::Vec3::Zero(), kd).ok() &&
                  model::joint_space_model(P, model::mass_model(P, model::Reduction::Full, payload, p0), kd, M, h).ok();
  if (!ok) throw std::runtime_error("start pose: no joint-space model");
  std::array<sim::drives::DriveParams, 4> p{};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& sc = cfg.master.drives[i].scaling;
    p[i].node_id = cfg.master.drives[i].node_id;
    p[i].cycle_period_s = 1e-9 * static_cast<double>(cfg.master.cycle_period_ns);
    p[i].gear_ratio = sc.gear_ratio;
    p[i].counts_per_rev = sc.counts_per_rev;
    p[i].direction = sc.direction;
    if (sc.rated_torque_mNm > 0) p[i].rated_torque_mNm = static_cast<std::uint32_t>(std::lround(sc.rated_torque_mNm));
    p[i].internal_rate_hz = rate_hz;
    const double J = i < 3 ? M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)) : J_phi;
    p[i].kv_velocity = 1000.0 * J / (sc.gear_ratio * sc.gear_ratio);
  }
  return p;
}

/// The plant behind holding brakes: it moves only while every drive is enabled or quick-stopping.
class BrakedPlant final : public sim::drives::Plant {
 public:
  explicit BrakedPlant(sim::drives::Plant& p) : p_(p) {}
  [[nodiscard]] std::size_t axes() const noexcept override { return p_.axes(); }
  void step(double dt, const double* tau) noexcept override {
    if (!brake_) p_.step(dt, tau);
  }
  [[nodiscard]] sim::drives::JointState joint(std::size_t a) const noexcept override { return p_.joint(a); }
  void set_brake(bool on) noexcept { brake_ = on; }

 private:
  sim::drives::Plant& p_;
  bool brake_ = true;
};

bool drives_powered(sim::drives::DriveSet& set) {
  for (std::size_t i = 0; i < set.size(); ++i) {
    const auto s = set.drive(i).state();
    if (s != canopen::cia402::State::OperationEnabled && s != canopen::cia402::State::QuickStopActive) return false;
  }
  return true;
}

/// The figures of one pass; compared bit for bit between passes.
struct PassFigures {
  std::uint64_t cycles = 0;
  std::size_t samples = 0;
  double rms_m = 0.0, max_m = 0.0, rms_q = 0.0;
  bool states_ok = false;
  std::string states;
  [[nodiscard]] bool same_as(const PassFigures& o) const {
    // The bit patterns: identical to the last bit (and NaN equal to itself).
    auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
    return cycles == o.cycles && samples == o.samples && bits(rms_m) == bits(o.rms_m) &&
           bits(max_m) == bits(o.max_m) && bits(rms_q) == bits(o.rms_q) && states == o.states;
  }
};

struct Sample {
  double t = 0.0;           ///< wall time since the start [s]
  std::uint64_t passes = 0;
  long rss = 0;             ///< [KiB]
  long fds = 0;
  std::uint64_t overruns = 0;
  double rms_m = 0.0;       ///< last pass
};

class Soak {
 public:
  explicit Soak(const Options& o) : o_(o) {
    const std::string text0 = read_text(o.config);
    // The trajectory first (its period from the configuration), then the configuration with it.
    const node::NodeConfig probe = node::read_node_config(config::parse_string(
        substitute(text0, "  file:", "\"unused.csv\""), o.config));
    traj_ = cl::ramped_test_trajectory(probe.control.period, o.ramp, o.duration);
    traj_path_ = o.out + "/trajectory.csv";
    if (!config::write_trajectory_csv(traj_path_, traj_, true)) throw std::runtime_error(traj_path_ + ": cannot write");
    std::string text = substitute(text0, "  file:", "\"" + traj_path_ + "\"");
    text = substitute(text, "  payload:", std::to_string(o.payload));
    cfg_ = node::read_node_config(config::parse_string(text, o.config));
    cfg_.master.sync_producer = true;

    std::string err;
    sim::mujoco::DeltaPlantOptions po;
    po.payload = o.payload;
    po.initial_pose = traj_.front().p;
    po.initial_phi = traj_.front().phi;
    robot_ = sim::mujoco::DeltaPlant::create(cfg_.robot.params, po, err);
    if (!robot_) throw std::runtime_error("plant: " + err);
    params_ = drive_params(cfg_, o.drive_rate, o.payload, traj_.front().p, robot_->phi_inertia());
    bus_ = std::make_unique<io::LoopbackBus>(2, 1024);
    ring_ = std::make_unique<node::TelemetryRing>(64);
    plant_ = std::make_unique<BrakedPlant>(*robot_);
    rec_.reserve(traj_.size() + 4096);
    rows_.reserve(traj_.size() + 4096);
  }

  /// One pass (see the top of the file).
  PassFigures pass() {
    model::CartesianSample rest = traj_.front();
    rest.pd.setZero();
    rest.phid = 0.0;
    if (!robot_->set_state(rest).ok()) throw std::runtime_error("plant: cannot set the start pose");
    // A fresh node and drive set on the kept bus, both queues emptied first.
    set_.reset();
    node_.reset();
    std::array<canopen::CanFrame, 64> sink{};
    for (std::size_t port = 0; port < 2; ++port)
      while (bus_->port(port).receive(sink.data(), sink.size()) > 0) {
      }
    std::string err;
    node_ = std::make_unique<node::Node>(cfg_, bus_->port(0), nullptr, ring_.get());
    if (!node_->configure(err)) throw std::runtime_error("node: " + err);
    plant_->set_brake(true);
    set_ = std::make_unique<sim::drives::DriveSet>(bus_->port(1), *plant_, params_.data(), 4,
                                                   sim::drives::Advance::LockStep);
    BrakedPlant& plant = *plant_;
    sim::drives::DriveSet& set = *set_;
    const auto period = static_cast<std::uint64_t>(cfg_.master.cycle_period_ns);
    set.start(static_cast<std::int64_t>(t_));
    std::vector<SupervisorState> states{node_->state()};
    rec_.clear();
    node_->request(node::kRequestStart);
    bool shutdown_sent = false;
    PassFigures f;
    const std::size_t max_cycles = traj_.size() + 20000;
    for (std::size_t k = 0; k < max_cycles; ++k) {
      plant.set_brake(!drives_powered(set));
      const node::CycleReport r = node_->cycle(t_);
      set.poll(static_cast<std::int64_t>(t_));
      node::TelemetryRecord x;
      while (ring_->pop(x)) rec_.push_back(x);
      if (r.state != states.back()) states.push_back(r.state);
      t_ += period;
      ++f.cycles;
      if (r.state == SupervisorState::Fault) break;
      if (r.state == SupervisorState::Stopped && !shutdown_sent) {
        node_->request(node::kRequestShutdown);
        shutdown_sent = true;
      }
      if (shutdown_sent && r.state == SupervisorState::Idle) break;
    }

    rows_.clear();
    for (const auto& r : rec_) {
      cl::Row w;
      w.cycle = r.cycle;
      w.t = 1e-9 * static_cast<double>(r.t_ns - rec_.front().t_ns);
      w.state = r.state;
      w.p_d = r.p_d;
      w.p = r.p;
      w.q_d = r.q_d;
      w.q = r.q;
      w.tau_ff = r.tau_ff;
      w.tau_cmd = r.tau_cmd;
      w.tau = r.tau;
      rows_.push_back(w);
    }
    using S = SupervisorState;
    for (const S s : states) f.states += (f.states.empty() ? "" : ">") + std::string(control::state_name(s));
    cl::Metrics m;
    try {
      m = cl::evaluate(rows_, traj_, o_.ramp);
    } catch (const std::exception& e) {
      auto st = std::make_unique<node::NodeStatus>();
      node_->read_status(*st);
      throw std::runtime_error(std::string(e.what()) + " (states " + f.states + ", " + std::to_string(rec_.size()) +
                               " records)\n" + node::format_status_text(cfg_, *st, nullptr));
    }
    f.samples = m.samples;
    f.rms_m = m.rms_m;
    f.max_m = m.max_m;
    f.rms_q = m.rms_q;
    const std::vector<S> want{S::Idle, S::Booting, S::Enabling, S::Running, S::Stopping, S::Stopped, S::Idle};
    f.states_ok = states == want;
    {
      auto st = std::make_unique<node::NodeStatus>();
      node_->read_status(*st);
      overruns_ += st->sync_overruns + st->tx_dropped + set.overruns() + set.tx_dropped();
    }
    if (robot_->status() != sim::mujoco::PlantStatus::Ok)
      throw std::runtime_error(std::string("plant: ") + sim::mujoco::describe(robot_->status()));
    return f;
  }

  /// Overrun counters summed over the passes so far: SYNC overruns, frames the node could
  /// not send, telemetry records dropped, drive substeps skipped and drive frames not sent.
  [[nodiscard]] std::uint64_t overruns() const { return overruns_ + ring_->dropped(); }

 private:
  Options o_;
  std::vector<model::CartesianSample> traj_;
  std::string traj_path_;
  node::NodeConfig cfg_;
  std::unique_ptr<sim::mujoco::DeltaPlant> robot_;
  std::array<sim::drives::DriveParams, 4> params_{};
  std::unique_ptr<io::LoopbackBus> bus_;
  std::unique_ptr<node::TelemetryRing> ring_;
  std::unique_ptr<node::Node> node_;
  std::unique_ptr<BrakedPlant> plant_;
  std::unique_ptr<sim::drives::DriveSet> set_;
  std::vector<node::TelemetryRecord> rec_;
  std::vector<cl::Row> rows_;
  std::uint64_t t_ = 1'000'000'000;
  std::uint64_t overruns_ = 0;
};

int run(const Options& o) {
  using Clock = std::chrono::steady_clock;
  Soak soak(o);
  std::vector<Sample> samples;
  std::vector<PassFigures> passes;
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto take = [&] {
    Sample s;
    s.t = elapsed();
    s.passes = passes.size();
    s.rss = rss_kib();
    s.fds = fd_count();
    s.overruns = soak.overruns();
    s.rms_m = passes.empty() ? 0.0 : passes.back().rms_m;
    samples.push_back(s);
    std::printf("%9.1f s  pass %6llu  RSS %8ld KiB  fds %3ld  overruns %llu  RMS %.17g m\n", s.t,
                static_cast<unsigned long long>(s.passes), s.rss, s.fds,
                static_cast<unsigned long long>(s.overruns), s.rms_m);
    std::fflush(stdout);
  };
  double next = 0.0;
  do {
    passes.push_back(soak.pass());
    if (elapsed() >= next) {
      take();
      next += o.sample;
    }
  } while (elapsed() < o.seconds);
  take();

  // Checks.
  std::vector<std::string> failed;
  const std::size_t warm = std::max<std::size_t>(
      2, static_cast<std::size_t>(std::ceil(o.warmup_fraction * static_cast<double>(samples.size()))));
  if (samples.size() < warm + 1) failed.push_back("too few samples for a warm-up and a check (run longer)");
  long rss_warm = 0, rss_max = 0, rss_min = 0;
  std::uint64_t ov_warm = 0;
  if (samples.size() >= warm + 1) {
    const Sample& w = samples[warm - 1];
    rss_warm = rss_max = rss_min = w.rss;
    ov_warm = w.overruns;
    for (std::size_t i = warm; i < samples.size(); ++i) {
      const Sample& s = samples[i];
      rss_max = std::max(rss_max, s.rss);
      rss_min = std::min(rss_min, s.rss);
      if (s.fds != w.fds && failed.size() < 20)
        failed.push_back("fds changed: " + std::to_string(w.fds) + " -> " + std::to_string(s.fds) + " at " +
                         std::to_string(s.t) + " s");
      if (s.overruns != ov_warm && failed.size() < 20)
        failed.push_back("overruns grew: " + std::to_string(ov_warm) + " -> " + std::to_string(s.overruns));
    }
    if (static_cast<double>(rss_max - rss_warm) > o.rss_bound_kib)
      failed.push_back("RSS grew " + std::to_string(rss_max - rss_warm) + " KiB after the warm-up (bound " +
                       std::to_string(static_cast<long>(o.rss_bound_kib)) + " KiB)");
  }
  std::size_t differing = 0, bad_states = 0;
  for (const auto& p : passes) {
    if (!p.same_as(passes.front())) ++differing;
    if (!p.states_ok) ++bad_states;
  }
  if (differing) failed.push_back(std::to_string(differing) + " passes with figures different from the first");
  if (bad_states) failed.push_back(std::to_string(bad_states) + " passes with a wrong state sequence (first: " +
                                   passes.front().states + ")");

  // Files.
  {
    std::ofstream f(o.out + "/samples.tsv");
    f << "t_s\tpasses\trss_kib\tfds\toverruns\trms_m\n";
    char b[256];
    for (const auto& s : samples) {
      std::snprintf(b, sizeof b, "%.3f\t%llu\t%ld\t%ld\t%llu\t%.17g\n", s.t, static_cast<unsigned long long>(s.passes),
                    s.rss, s.fds, static_cast<unsigned long long>(s.overruns), s.rms_m);
      f << b;
    }
  }
  {
    std::ofstream f(o.out + "/passes.tsv");
    f << "pass\tcycles\tsamples\trms_m\tmax_m\trms_q_rad\tstates\n";
    char b[512];
    for (std::size_t i = 0; i < passes.size(); ++i) {
      const auto& p = passes[i];
      std::snprintf(b, sizeof b, "%zu\t%llu\t%zu\t%.17g\t%.17g\t%.17g\t%s\n", i + 1,
                    static_cast<unsigned long long>(p.cycles), p.samples, p.rms_m, p.max_m, p.rms_q, p.states.c_str());
      f << b;
    }
  }
  const PassFigures& a = passes.front();
  unsigned long long total_cycles = 0;
  for (const auto& p : passes) total_cycles += p.cycles;
  const PassFigures& z = passes.back();
  const bool ok = failed.empty();
  {
    // name, wall s, passes, cycles, RSS warm/max KiB, fds, overruns, RMS first/last, result
    std::ofstream f(o.out + "/soak.tsv");
    char b[1024];
    std::snprintf(b, sizeof b, "%.0f\t%zu\t%llu\t%ld\t%ld\t%ld\t%ld\t%llu\t%llu\t%.17g\t%.17g\t%zu\t%s\n",
                  samples.back().t, passes.size(),
                  total_cycles, rss_warm, rss_max,
                  samples.front().fds, samples.back().fds, static_cast<unsigned long long>(ov_warm),
                  static_cast<unsigned long long>(samples.back().overruns), a.rms_m, z.rms_m, differing,
                  ok ? "ok" : "FAILED");
    f << b;
  }
  std::printf("\n| | first pass | last pass |\n|---|---:|---:|\n");
  std::printf("| RMS path error [m] | %.17g | %.17g |\n", a.rms_m, z.rms_m);
  std::printf("| max path error [m] | %.17g | %.17g |\n", a.max_m, z.max_m);
  std::printf("| RMS crank error [rad] | %.17g | %.17g |\n", a.rms_q, z.rms_q);
  std::printf("| cycles | %llu | %llu |\n", static_cast<unsigned long long>(a.cycles),
              static_cast<unsigned long long>(z.cycles));
  std::printf("\nsoak: %.0f s, %zu passes (%llu node cycles), RSS %ld KiB after warm-up (%zu samples), max %ld, "
              "min %ld (bound +%.0f KiB), fds %ld, overruns %llu, passes differing from the first: %zu\n",
              samples.back().t, passes.size(), total_cycles, rss_warm,
              warm, rss_max, rss_min, o.rss_bound_kib, samples.back().fds,
              static_cast<unsigned long long>(samples.back().overruns), differing);
  for (const auto& s : failed) std::fprintf(stderr, "soak: FAILED: %s\n", s.c_str());
  std::printf("soak: %s\n", ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"delta-soak: the node replaying a trajectory pass after pass, resources sampled"};
  Options o;
  app.add_option("--config", o.config, "bench configuration")->capture_default_str();
  app.add_option("--out", o.out, "output directory (created)")->capture_default_str();
  app.add_option("--seconds", o.seconds, "wall time [s]")->capture_default_str();
  app.add_option("--sample", o.sample, "wall time between samples [s]")->capture_default_str();
  app.add_option("--duration", o.duration, "trajectory length including the ramp [s]")->capture_default_str();
  app.add_option("--ramp", o.ramp, "ramp-in from rest [s]")->capture_default_str();
  app.add_option("--payload", o.payload, "payload of the robot and the model's belief [kg]")->capture_default_str();
  app.add_option("--drive-rate", o.drive_rate, "drive loop and plant substep rate [Hz]")->capture_default_str();
  app.add_option("--warmup-fraction", o.warmup_fraction, "share of the samples that is warm-up")->capture_default_str();
  app.add_option("--rss-bound-kib", o.rss_bound_kib, "allowed RSS growth after the warm-up [KiB]")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    std::filesystem::create_directories(o.out);
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "delta-soak: %s\n", e.what());
    return 2;
  }
}
