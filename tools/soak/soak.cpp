// delta-soak: ONE controller node running continuously for a long time, following a
// pose stream that repeats without end, with its resources sampled, and the checks of
// a soak.
//
//   delta-soak --seconds S --sample N --out DIR [--config FILE] [--ramp S] [--t-end S]
//              [--ramp-out S] [--dwell S] [--warmup-fraction F] [--rss-bound-kib K]
//              [--rel-bound R]
//
// The set-up is the closed-loop bench's (tools/closedloop, delta-closedloop sim), built
// ONCE and kept for the whole run: one node (producer mode, the daemon's Node class), one
// loopback bus, one set of four simulated CiA 402 drives in lock-step and one rigid
// MuJoCo robot (0.5 kg payload), on a simulated clock. The node is started once (boot,
// SDO configuration, enable) and then stays Running: its pose source is the looping
// source (control/loop_source.hpp), one repetition = from rest at home a quintic ramp
// onto the report's test trajectory (--ramp), the trajectory up to --t-end, a quintic
// from that state back to rest at home (--ramp-out), a dwell at home (--dwell); again
// and again. When the wall time is up it runs on to the end of the next dwell, then the
// node is shut down (controlled stop, disable).
//
// Per repetition (reps.tsv): the RMS and maximum path error |p_d(n) - FK(q(n + 2))|
// over the whole repetition (the desired pose of cycle n is the target of the next
// SYNC; its feedback reaches the node one cycle later, as in tools/closedloop), the RMS
// path error over the stretch of the trajectory itself (ramp <= t <= t_end), the RMS
// crank error |q_d(n) - q(n + 2)| over the three cranks, and the residual motion when the
// repetition starts (distance from home [m], largest crank speed [rad/s]). Every
// `--sample` seconds of wall time (and at the end, samples.tsv): wall time, node cycles,
// repetitions, resident set size (VmRSS, KiB), open file descriptors (/proc/self/fd),
// the overrun counters (SYNC overruns + frames the node could not send + telemetry
// records dropped + drive substeps skipped + drive frames not sent), the last RMS.
//
// Checks at the end:
//   - memory: max RSS after the warm-up (the first --warmup-fraction of the samples, at
//     least two) minus the RSS at the end of the warm-up <= --rss-bound-kib;
//   - fds: the same count in every sample after the warm-up;
//   - overruns: zero growth after the warm-up (lock-step: there are none at all);
//   - the node: Running the whole time (states idle > booting > enabling > running, and
//     at the end, shut down at rest after a dwell, > [stopping >] stopped > idle), every
//     desired pose the source's sample;
//   - tracking: the last complete repetition's figures of the motion (RMS and maximum
//     path error, RMS over the stretch, RMS crank error, residual motion at its start)
//     against the first's, bit for bit (--rel-bound R > 0 would allow a relative
//     difference R instead; the run reports the largest relative difference to the
//     first repetition over all repetitions); and from the second repetition on every
//     repetition, its dwell included, bit for bit the same as the one before. The first
//     dwell is not compared: the robot settles there from where enabling left it, every
//     later dwell from the end of a ramp-out (--dwell-first 1, the default, puts the
//     dwell at the start of each repetition, so the first ramp starts from rest too).
//     Measured: the robot comes back to exactly the same rest state (crank speed 0,
//     5.3e-8 m from home under gravity) at the end of every dwell, so nothing needs a
//     tolerance.
// Writes DIR/samples.tsv, DIR/reps.tsv and DIR/soak.tsv (one summary row for
// RELIABILITY.md, tools/reliability.sh), prints the sample table. Exit status 0 if every
// check holds, 1 if one failed, 2 on bad arguments or set-up. Units: SI; path errors in
// metres.
#include <CLI/CLI.hpp>
#include <dirent.h>
#include <unistd.h>

#include <algorithm>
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

#include "rig.hpp"
#include "delta/config/yaml.hpp"
#include "delta/control/loop_source.hpp"
#include "delta/io/loopback.hpp"
#include "delta/model/dynamics.hpp"
#include "delta/model/kinematics.hpp"
#include "delta/node/config.hpp"
#include "delta/node/node.hpp"
#include "delta/node/status.hpp"
#include "delta/node/telemetry.hpp"
#include "delta/rt/log.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/mujoco/delta_plant.hpp"

namespace {

using namespace delta;
using control::SupervisorState;

struct Options {
  std::string config = std::string(DELTA_SOURCE_DIR) + "/config/closedloop/closedloop.yaml";
  std::string out = "soak";
  double seconds = 1800.0;        ///< wall time to run [s]
  double sample = 30.0;           ///< wall time between samples [s]
  control::LoopShape shape{0.5, 2.6, 0.3, 0.5, true};  ///< one repetition [s], the dwell first
  double payload = 0.5;           ///< the simulated robot's payload and the model's belief [kg]
  double drive_rate = 4000.0;     ///< drive loop and plant substep rate [Hz]
  double warmup_fraction = 0.1;   ///< share of the samples that is warm-up
  double rss_bound_kib = 256.0;   ///< allowed RSS growth after the warm-up [KiB]
  double rel_bound = 0.0;         ///< allowed relative difference first / last repetition (0: bit for bit)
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

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

/// The figures of one repetition.
struct RepFigures {
  std::uint64_t index = 0;    ///< 0-based repetition number
  std::uint64_t samples = 0;  ///< path error samples of the motion (ramp-in, stretch, ramp-out)
  double sum_sq = 0.0, max_m = 0.0;
  double sum_sq_stretch = 0.0;
  std::uint64_t n_stretch = 0;
  double sum_sq_q = 0.0;
  std::uint64_t n_dwell = 0;  ///< path error samples of the dwell
  double sum_sq_dwell = 0.0, max_dwell_m = 0.0;
  double start_dist_m = 0.0;  ///< |FK(q) - home| when the ramp onto the trajectory starts [m]
  double start_speed = 0.0;   ///< max |qd| of the cranks then [rad/s]
  [[nodiscard]] double rms_m() const { return samples ? std::sqrt(sum_sq / static_cast<double>(samples)) : 0.0; }
  [[nodiscard]] double rms_stretch_m() const {
    return n_stretch ? std::sqrt(sum_sq_stretch / static_cast<double>(n_stretch)) : 0.0;
  }
  [[nodiscard]] double rms_q() const {
    return samples ? std::sqrt(sum_sq_q / (3.0 * static_cast<double>(samples))) : 0.0;
  }
  [[nodiscard]] double rms_dwell_m() const {
    return n_dwell ? std::sqrt(sum_sq_dwell / static_cast<double>(n_dwell)) : 0.0;
  }
  /// The tracking figures of the motion, bit for bit.
  [[nodiscard]] bool same_as(const RepFigures& o) const {
    return samples == o.samples && bits(rms_m()) == bits(o.rms_m()) && bits(max_m) == bits(o.max_m) &&
           bits(rms_stretch_m()) == bits(o.rms_stretch_m()) && bits(rms_q()) == bits(o.rms_q()) &&
           bits(start_dist_m) == bits(o.start_dist_m) && bits(start_speed) == bits(o.start_speed);
  }
  /// Those and the dwell's figures, bit for bit.
  [[nodiscard]] bool all_same_as(const RepFigures& o) const {
    return same_as(o) && n_dwell == o.n_dwell && bits(rms_dwell_m()) == bits(o.rms_dwell_m()) &&
           bits(max_dwell_m) == bits(o.max_dwell_m);
  }
  /// Largest relative difference of the motion's tracking figures to `o`.
  [[nodiscard]] double rel_diff(const RepFigures& o) const {
    auto r = [](double a, double b) { return b != 0.0 ? std::abs(a - b) / std::abs(b) : std::abs(a - b); };
    return std::max({r(rms_m(), o.rms_m()), r(max_m, o.max_m), r(rms_stretch_m(), o.rms_stretch_m()),
                     r(rms_q(), o.rms_q())});
  }
};

struct Sample {
  double t = 0.0;  ///< wall time since the start [s]
  std::uint64_t cycles = 0, reps = 0;
  long rss = 0;  ///< [KiB]
  long fds = 0;
  std::uint64_t overruns = 0;
  double rms_m = 0.0;  ///< last complete repetition
};

class Soak {
 public:
  explicit Soak(const Options& o) : o_(o) {
    std::string text = read_text(o.config);
    // The pose input is replaced by the looping source after configure(); the built-in
    // test trajectory needs no file.
    text = substitute(text, "  source:", "test_trajectory");
    text = substitute(text, "  payload:", std::to_string(o.payload));
    cfg_ = node::read_node_config(config::parse_string(text, o.config));
    cfg_.master.sync_producer = true;
    period_s_ = cfg_.control.period;
    cycle_ = control::test_trajectory_cycle(period_s_, o.shape);
    if (cycle_.empty()) throw std::runtime_error("repetition: invalid shape (ramp, t-end, ramp-out, dwell)");
    source_ = std::make_unique<control::LoopingPoseSource>(cycle_);
    n_ = cycle_.size();
    q_lead_ = control::knot_lead_cycles(cfg_.control, 0);
    n_motion_ = n_ - static_cast<std::uint64_t>(std::llround(o.shape.dwell / period_s_));
    ramp_start_ = o.shape.dwell_first ? static_cast<std::uint64_t>(std::llround(o.shape.dwell / period_s_)) : 0;
    home_ = cycle_.front();

    std::string err;
    sim::mujoco::DeltaPlantOptions po;
    po.payload = o.payload;
    po.initial_pose = home_.p;
    po.initial_phi = home_.phi;
    robot_ = sim::mujoco::DeltaPlant::create(cfg_.robot.params, po, err);
    if (!robot_) throw std::runtime_error("plant: " + err);
    params_ = closedloop::bench_drives(cfg_, o.drive_rate, o.payload, home_.p, robot_->phi_inertia());
    bus_ = std::make_unique<io::LoopbackBus>(2, 1024);
    ring_ = std::make_unique<node::TelemetryRing>(64);
    plant_ = std::make_unique<closedloop::BrakedPlant>(*robot_);
    log_ = std::make_unique<rt::LogQueue>();
    node_ = std::make_unique<node::Node>(cfg_, bus_->port(0), log_.get(), ring_.get());
    if (!node_->configure(err)) throw std::runtime_error("node: " + err);
    node_->set_pose_source(source_.get());
    set_ = std::make_unique<sim::drives::DriveSet>(bus_->port(1), *plant_, params_.data(), 4,
                                                   sim::drives::Advance::LockStep);
    set_->start(static_cast<std::int64_t>(t_));
    states_.push_back(node_->state());
    reps_file_ = std::fopen((o.out + "/reps.tsv").c_str(), "w");
    if (reps_file_ == nullptr) throw std::runtime_error(o.out + "/reps.tsv: cannot write");
    std::fprintf(reps_file_,
                 "rep\tsamples\trms_m\tmax_m\trms_stretch_m\trms_q_rad\trms_dwell_m\tmax_dwell_m\tstart_dist_m\t"
                 "start_speed_rad_s\tsame_as_previous\trel_diff_first\n");
    node_->request(node::kRequestStart);
  }
  ~Soak() {
    if (reps_file_ != nullptr) std::fclose(reps_file_);
  }
  Soak(const Soak&) = delete;
  Soak& operator=(const Soak&) = delete;

  /// One control cycle of node, drives and plant; the telemetry consumed. False once
  /// the node faulted.
  bool cycle() {
    plant_->hold(!closedloop::drives_powered(*set_));
    const node::CycleReport r = node_->cycle(t_);
    set_->poll(static_cast<std::int64_t>(t_));
    node::TelemetryRecord x;
    while (ring_->pop(x)) consume(x);
    rt::LogRecord lr;
    while (log_->pop(lr))
      if (lr.level >= rt::LogLevel::Warn) {
        // The node's warnings and errors are failures of a soak: printed (the first few), counted.
        if (warnings_ < 20)
          std::fprintf(stderr, "soak: cycle %llu: %s\n", static_cast<unsigned long long>(cycles_),
                       rt::format_record(lr).c_str());
        ++warnings_;
      }
    if (r.state != states_.back()) states_.push_back(r.state);
    t_ += static_cast<std::uint64_t>(cfg_.master.cycle_period_ns);
    ++cycles_;
    return r.state != SupervisorState::Fault;
  }

  /// Until Running (boot, configuration, enable); false if it did not get there.
  bool start() {
    for (int k = 0; k < 20000; ++k) {
      if (!cycle()) return false;
      if (node_->state() == SupervisorState::Running) return true;
    }
    return false;
  }

  /// Shutdown at the end: controlled stop, disable, Idle; false if it did not end there.
  bool shutdown() {
    node_->request(node::kRequestShutdown);
    for (int k = 0; k < 20000; ++k) {
      if (!cycle()) return false;
      if (node_->state() == SupervisorState::Idle) return true;
    }
    return false;
  }

  /// Overrun counters: SYNC overruns, frames the node could not send, telemetry records
  /// dropped, drive substeps skipped and drive frames not sent.
  [[nodiscard]] std::uint64_t overruns() const {
    auto st = std::make_unique<node::NodeStatus>();
    node_->read_status(*st);
    return st->sync_overruns + st->tx_dropped + ring_->dropped() + set_->overruns() + set_->tx_dropped();
  }
  [[nodiscard]] std::string states() const {
    std::string s;
    for (const SupervisorState x : states_) s += (s.empty() ? "" : ">") + std::string(control::state_name(x));
    return s;
  }
  /// The node's status board as text (for a failure's report).
  [[nodiscard]] std::string status_text() const {
    auto st = std::make_unique<node::NodeStatus>();
    node_->read_status(*st);
    return node::format_status_text(cfg_, *st, nullptr);
  }
  [[nodiscard]] bool plant_ok() const { return robot_->status() == sim::mujoco::PlantStatus::Ok; }
  [[nodiscard]] std::uint64_t cycles() const { return cycles_; }
  /// The next desired pose is the first of a ramp onto the trajectory (a dwell just ended).
  [[nodiscard]] bool at_end_of_dwell() const { return rows_ > 0 && rows_ % n_ == ramp_start_; }
  [[nodiscard]] std::uint64_t warnings() const { return warnings_; }
  [[nodiscard]] std::uint64_t pose_mismatches() const { return pose_mismatch_; }
  [[nodiscard]] std::uint64_t cycle_length() const { return n_; }
  [[nodiscard]] double period_s() const { return period_s_; }
  [[nodiscard]] std::uint64_t complete() const { return complete_; }
  [[nodiscard]] const RepFigures& first() const { return first_; }
  [[nodiscard]] const RepFigures& last() const { return last_; }
  [[nodiscard]] double max_rel_first() const { return max_rel_first_; }
  /// First repetition from which on every one is bit-identical to its predecessor
  /// (0-based; complete() if the last two differ).
  [[nodiscard]] std::uint64_t settled_from() const { return settled_from_; }
  [[nodiscard]] std::uint64_t reps_differing_from_first() const { return differing_first_; }

 private:
  /// One telemetry record: rows of the Running state after the entry row are numbered
  /// r = 0, 1, ... (decimation 1); row r carries source sample r (checked bit for bit).
  void consume(const node::TelemetryRecord& x) {
    if (static_cast<SupervisorState>(x.state) != SupervisorState::Running) return;
    if (!entered_) {
      // The cycle that entered Running holds the pose where the robot is; the source's
      // sample 0 is the target of the next one.
      entered_ = true;
      return;
    }
    const std::uint64_t r = rows_++;
    const std::uint64_t k = r % n_;
    const model::CartesianSample& s = cycle_[static_cast<std::size_t>(k)];
    if (bits(x.p_d[0]) != bits(s.p[0]) || bits(x.p_d[1]) != bits(s.p[1]) || bits(x.p_d[2]) != bits(s.p[2]) ||
        bits(x.p_d[3]) != bits(s.phi)) {
      if (pose_mismatch_ == 0)
        std::fprintf(stderr, "soak: row %llu: desired (%.17g, %.17g, %.17g, %.17g), sample %llu (%.17g, %.17g, %.17g, %.17g)\n",
                     static_cast<unsigned long long>(r), x.p_d[0], x.p_d[1], x.p_d[2], x.p_d[3],
                     static_cast<unsigned long long>(k), s.p[0], s.p[1], s.p[2], s.phi);
      ++pose_mismatch_;
    }
    if (k == 0) {
      RepFigures& f = open_[static_cast<std::size_t>((r / n_) % 2)];
      f = RepFigures{};
      f.index = r / n_;
    }
    if (k == ramp_start_) {
      // The ramp onto the trajectory starts: the residual motion of the robot here.
      RepFigures& f = open_[static_cast<std::size_t>((r / n_) % 2)];
      f.index = r / n_;
      f.start_dist_m = std::sqrt((x.p[0] - home_.p[0]) * (x.p[0] - home_.p[0]) +
                                 (x.p[1] - home_.p[1]) * (x.p[1] - home_.p[1]) +
                                 (x.p[2] - home_.p[2]) * (x.p[2] - home_.p[2]));
      f.start_speed = std::max({std::abs(x.qd[0]), std::abs(x.qd[1]), std::abs(x.qd[2])});
    }
    // Row r's measurement against the desired pose of row r - 2 (lag 2).
    if (r >= 2) {
      const Hist& h = hist_[static_cast<std::size_t>((r - 2) % 3)];
      RepFigures& f = open_[static_cast<std::size_t>(((r - 2) / n_) % 2)];
      // The crank targets lead the poses by q_lead_ rows (cubic CSP: a row's q_d is the
      // knot one period further on), as delta-closedloop analyze --q-lead compares them.
      const Hist& hq = hist_[static_cast<std::size_t>((r - 2 - (r >= 3 ? q_lead_ : 0)) % 3)];
      double e2 = 0.0, q2 = 0.0;
      for (std::size_t i = 0; i < 3; ++i) {
        e2 += (h.p_d[i] - x.p[i]) * (h.p_d[i] - x.p[i]);
        q2 += (hq.q_d[i] - x.q[i]) * (hq.q_d[i] - x.q[i]);
      }
      // Cycle sample of the desired pose, counted from the start of the ramp onto the
      // trajectory: the motion is the first n_motion_ of them, the dwell the rest.
      const std::uint64_t km = ((r - 2) % n_ + n_ - ramp_start_) % n_;
      if (km < n_motion_) {
        ++f.samples;
        f.sum_sq += e2;
        f.max_m = std::max(f.max_m, std::sqrt(e2));
        f.sum_sq_q += q2;
        const double t = static_cast<double>(km) * period_s_;  // trajectory time
        if (t >= o_.shape.ramp_in - 1e-9 && t <= o_.shape.t_end + 1e-9) {
          f.sum_sq_stretch += e2;
          ++f.n_stretch;
        }
      } else {
        ++f.n_dwell;
        f.sum_sq_dwell += e2;
        f.max_dwell_m = std::max(f.max_dwell_m, std::sqrt(e2));
      }
      if ((r - 2) % n_ == n_ - 1) finish(f);
    }
    Hist& w = hist_[static_cast<std::size_t>(r % 3)];
    for (std::size_t i = 0; i < 3; ++i) {
      w.p_d[i] = x.p_d[i];
      w.q_d[i] = x.q_d[i];
    }
  }

  void finish(const RepFigures& f) {
    const bool same_prev = complete_ > 0 && f.all_same_as(last_);
    if (complete_ == 0) first_ = f;
    const double rel = f.rel_diff(first_);
    max_rel_first_ = std::max(max_rel_first_, rel);
    if (!f.same_as(first_)) ++differing_first_;
    if (complete_ > 0 && !same_prev) settled_from_ = complete_;
    last_ = f;
    ++complete_;
    std::fprintf(reps_file_, "%llu\t%llu\t%.17g\t%.17g\t%.17g\t%.17g\t%.17g\t%.17g\t%.17g\t%.17g\t%d\t%.17g\n",
                 static_cast<unsigned long long>(f.index) + 1ULL, static_cast<unsigned long long>(f.samples), f.rms_m(),
                 f.max_m, f.rms_stretch_m(), f.rms_q(), f.rms_dwell_m(), f.max_dwell_m, f.start_dist_m,
                 f.start_speed, same_prev ? 1 : 0, rel);
    std::fflush(reps_file_);
  }

  struct Hist {
    std::array<double, 3> p_d{}, q_d{};
  };

  Options o_;
  node::NodeConfig cfg_;
  double period_s_ = 0.0;
  std::vector<model::CartesianSample> cycle_;
  std::unique_ptr<control::LoopingPoseSource> source_;
  std::uint64_t n_ = 0;
  std::uint64_t q_lead_ = 0;      ///< rows by which q_d leads p_d
  std::uint64_t n_motion_ = 0;    ///< cycle samples of the motion (the rest is the dwell)
  std::uint64_t ramp_start_ = 0;  ///< cycle sample where the ramp onto the trajectory begins
  model::CartesianSample home_{};
  std::unique_ptr<sim::mujoco::DeltaPlant> robot_;
  std::array<sim::drives::DriveParams, 4> params_{};
  std::unique_ptr<io::LoopbackBus> bus_;
  std::unique_ptr<node::TelemetryRing> ring_;
  std::unique_ptr<rt::LogQueue> log_;
  std::uint64_t warnings_ = 0;
  std::unique_ptr<closedloop::BrakedPlant> plant_;
  std::unique_ptr<node::Node> node_;
  std::unique_ptr<sim::drives::DriveSet> set_;
  std::vector<SupervisorState> states_;
  std::FILE* reps_file_ = nullptr;
  std::uint64_t t_ = 1'000'000'000;
  std::uint64_t cycles_ = 0, rows_ = 0, pose_mismatch_ = 0;
  bool entered_ = false;
  std::array<Hist, 3> hist_{};
  std::array<RepFigures, 2> open_{};  ///< repetitions being measured (the lag spans a boundary)
  RepFigures first_{}, last_{};
  std::uint64_t complete_ = 0, differing_first_ = 0, settled_from_ = 0;
  double max_rel_first_ = 0.0;
};

int run(const Options& o) {
  using Clock = std::chrono::steady_clock;
  Soak soak(o);
  std::vector<Sample> samples;
  samples.reserve(static_cast<std::size_t>(o.seconds / o.sample) + 16);
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto take = [&] {
    Sample s;
    s.t = elapsed();
    s.cycles = soak.cycles();
    s.reps = soak.complete();
    s.rss = rss_kib();
    s.fds = fd_count();
    s.overruns = soak.overruns();
    s.rms_m = soak.complete() ? soak.last().rms_m() : 0.0;
    samples.push_back(s);
    std::printf("%9.1f s  cycle %9llu  rep %6llu  RSS %8ld KiB  fds %3ld  overruns %llu  RMS %.17g m\n", s.t,
                static_cast<unsigned long long>(s.cycles), static_cast<unsigned long long>(s.reps), s.rss, s.fds,
                static_cast<unsigned long long>(s.overruns), s.rms_m);
    std::fflush(stdout);
  };

  std::vector<std::string> failed;
  bool running = soak.start();
  if (!running) failed.push_back("the node did not reach Running (states " + soak.states() + ")");
  double next = 0.0;
  while (running) {
    if (!soak.cycle()) {
      failed.push_back("the node faulted (states " + soak.states() + ")\n" + soak.status_text());
      running = false;
      break;
    }
    if (soak.cycles() % 64 == 0) {
      const double e = elapsed();
      if (e >= next) {
        take();
        next += o.sample;
      }
      if (e >= o.seconds) break;
    }
  }
  // The end at a fixed point of a repetition, the same every run: run on to the end of
  // the next dwell (the robot at rest at home; the repetition before it complete).
  while (running && !soak.at_end_of_dwell())
    if (!soak.cycle()) {
      failed.push_back("the node faulted (states " + soak.states() + ")\n" + soak.status_text());
      running = false;
    }
  take();
  const std::string states_running = soak.states();
  if (running && !soak.shutdown()) failed.push_back("shutdown did not end in Idle (states " + soak.states() + ")");
  if (!soak.plant_ok()) failed.push_back("the plant reported a problem");

  // Checks.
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
  const std::string want = "idle>booting>enabling>running";
  if (states_running != want) failed.push_back("states while soaking " + states_running + " (expected " + want + ")");
  // The shutdown from rest: a stop with nothing to decelerate may be done in the cycle it starts.
  if (soak.states() != want + ">stopping>stopped>idle" && soak.states() != want + ">stopped>idle")
    failed.push_back("states " + soak.states() + " (expected " + want + "[>stopping]>stopped>idle)");
  if (soak.warnings() != 0) failed.push_back(std::to_string(soak.warnings()) + " warnings or errors of the node");
  if (soak.pose_mismatches() != 0)
    failed.push_back(std::to_string(soak.pose_mismatches()) + " desired poses differ from the source's samples");
  if (soak.complete() < 2) failed.push_back("fewer than two complete repetitions (run longer)");
  const RepFigures& a = soak.first();
  const RepFigures& z = soak.last();
  const bool identical = soak.complete() >= 2 && z.same_as(a);
  const double rel_last = z.rel_diff(a);
  if (soak.complete() >= 2 && !identical && !(rel_last <= o.rel_bound))
    failed.push_back("last repetition differs from the first by " + std::to_string(rel_last) +
                     " relative (bound " + std::to_string(o.rel_bound) + ")");
  if (soak.complete() >= 2 && z.samples != a.samples) failed.push_back("repetitions of different lengths");
  // From the second repetition on the robot comes back to the same rest state each time:
  // every repetition, its dwell included, bit for bit the same as the one before.
  if (soak.complete() >= 3 && soak.settled_from() > 1)
    failed.push_back("repetition " + std::to_string(soak.settled_from() + 1) +
                     " differs from the one before (dwell included)");

  // Files.
  {
    std::ofstream f(o.out + "/samples.tsv");
    f << "t_s\tcycles\treps\trss_kib\tfds\toverruns\trms_m\n";
    char b[256];
    for (const auto& s : samples) {
      std::snprintf(b, sizeof b, "%.3f\t%llu\t%llu\t%ld\t%ld\t%llu\t%.17g\n", s.t,
                    static_cast<unsigned long long>(s.cycles), static_cast<unsigned long long>(s.reps), s.rss, s.fds,
                    static_cast<unsigned long long>(s.overruns), s.rms_m);
      f << b;
    }
  }
  const bool ok = failed.empty();
  {
    // wall s, repetitions, cycles, RSS warm/max KiB, fds start/end, overruns warm/end,
    // RMS first/last, last vs first (identical or the relative difference), result
    std::ofstream f(o.out + "/soak.tsv");
    char b[1024];
    char cmp[64];
    if (identical)
      std::snprintf(cmp, sizeof cmp, "identical");
    else
      std::snprintf(cmp, sizeof cmp, "%.3g", rel_last);
    std::snprintf(b, sizeof b, "%.0f\t%llu\t%llu\t%ld\t%ld\t%ld\t%ld\t%llu\t%llu\t%.17g\t%.17g\t%s\t%s\n",
                  samples.back().t, static_cast<unsigned long long>(soak.complete()),
                  static_cast<unsigned long long>(soak.cycles()), rss_warm, rss_max, samples.front().fds,
                  samples.back().fds, static_cast<unsigned long long>(ov_warm),
                  static_cast<unsigned long long>(samples.back().overruns), a.rms_m(), z.rms_m(), cmp,
                  ok ? "ok" : "FAILED");
    f << b;
  }
  std::printf("\n| | first repetition | last repetition |\n|---|---:|---:|\n");
  std::printf("| RMS path error [m] | %.17g | %.17g |\n", a.rms_m(), z.rms_m());
  std::printf("| max path error [m] | %.17g | %.17g |\n", a.max_m, z.max_m);
  std::printf("| RMS path error, trajectory stretch [m] | %.17g | %.17g |\n", a.rms_stretch_m(), z.rms_stretch_m());
  std::printf("| RMS crank error [rad] | %.17g | %.17g |\n", a.rms_q(), z.rms_q());
  std::printf("| distance from home at its start [m] | %.17g | %.17g |\n", a.start_dist_m, z.start_dist_m);
  std::printf("| crank speed at its start [rad/s] | %.17g | %.17g |\n", a.start_speed, z.start_speed);
  std::printf("| samples | %llu | %llu |\n", static_cast<unsigned long long>(a.samples),
              static_cast<unsigned long long>(z.samples));
  std::printf("\nsoak: %.0f s, one node, %llu node cycles (%.1f s simulated), %llu complete repetitions of %llu "
              "cycles; RSS %ld KiB after warm-up (%zu samples), max %ld, min %ld (bound +%.0f KiB), fds %ld, "
              "overruns %llu; last vs first repetition: %s (relative %.3g, largest over all %.3g; %llu differ "
              "from the first; bit-identical to the previous from repetition %llu on)\n",
              samples.back().t, static_cast<unsigned long long>(soak.cycles()),
              static_cast<double>(soak.cycles()) * soak.period_s(),
              static_cast<unsigned long long>(soak.complete()), static_cast<unsigned long long>(soak.cycle_length()),
              rss_warm, warm, rss_max, rss_min, o.rss_bound_kib, samples.back().fds,
              static_cast<unsigned long long>(samples.back().overruns), identical ? "identical" : "different",
              rel_last, soak.max_rel_first(), static_cast<unsigned long long>(soak.reps_differing_from_first()),
              static_cast<unsigned long long>(soak.settled_from()) + 1ULL);
  for (const auto& s : failed) std::fprintf(stderr, "soak: FAILED: %s\n", s.c_str());
  std::printf("soak: %s\n", ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"delta-soak: one node following a repeating pose stream for a long time, resources sampled"};
  Options o;
  app.add_option("--config", o.config, "bench configuration")->capture_default_str();
  app.add_option("--out", o.out, "output directory (created)")->capture_default_str();
  app.add_option("--seconds", o.seconds, "wall time [s]")->capture_default_str();
  app.add_option("--sample", o.sample, "wall time between samples [s]")->capture_default_str();
  app.add_option("--ramp", o.shape.ramp_in, "ramp from home onto the trajectory [s]")->capture_default_str();
  app.add_option("--t-end", o.shape.t_end, "trajectory time where the stretch ends [s]")->capture_default_str();
  app.add_option("--ramp-out", o.shape.ramp_out, "quintic back to rest at home [s]")->capture_default_str();
  app.add_option("--dwell", o.shape.dwell, "rest at home before the next repetition [s]")->capture_default_str();
  app.add_option("--dwell-first", o.shape.dwell_first, "each repetition begins with the dwell (1) or ends with it (0)")
      ->capture_default_str();
  app.add_option("--payload", o.payload, "payload of the robot and the model's belief [kg]")->capture_default_str();
  app.add_option("--drive-rate", o.drive_rate, "drive loop and plant substep rate [Hz]")->capture_default_str();
  app.add_option("--warmup-fraction", o.warmup_fraction, "share of the samples that is warm-up")->capture_default_str();
  app.add_option("--rss-bound-kib", o.rss_bound_kib, "allowed RSS growth after the warm-up [KiB]")
      ->capture_default_str();
  app.add_option("--rel-bound", o.rel_bound, "allowed relative difference last / first repetition (0: bit for bit)")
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
