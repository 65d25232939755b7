// deltactd-sim: the daemon (run_daemon, the code of deltactd) on an in-process bus, for
// the daemon's native tests: port 0 of a loopback bus is the daemon's, port 1 hosts the
// simulated CiA 402 drives of the configuration (real time, an inertia per axis starting
// at the first pose), port 2 records every frame in candump -L format. Same command line
// as deltactd (--iface names the lock only). Test harness, not a product.
//
// Environment:
//   DELTA_SIM_NODES=1,2,3         only these drives are on the bus (default: all four)
//   DELTA_SIM_SDO_ABORT=N:IDX:CODE drive N aborts every SDO access to IDX with CODE
//   DELTA_SIM_FAULT=N:S           drive N faults (EMCY 0x2310) S seconds after power-on
//   DELTA_SIM_CAPTURE=PATH        the bus in candump -L format ("(t) sim ID#DATA")
//   DELTA_SIM_LINGER_MS=MS        after the daemon is done, the drives run on this long
//   DELTA_SIM_REPORT=PATH         then each drive's state, one line per drive:
//     node N nmt NMT cia402 STATE consumer 0xVALUE emcy_after_exit CODES
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "daemon.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/io/loopback.hpp"
#include "delta/model/kinematics.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/plant.hpp"

namespace {

using namespace delta;

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

const char* nmt_name(canopen::NmtState s) {
  switch (s) {
    case canopen::NmtState::BootUp: return "boot-up";
    case canopen::NmtState::Stopped: return "stopped";
    case canopen::NmtState::Operational: return "operational";
    case canopen::NmtState::PreOperational: return "pre-operational";
  }
  return "?";
}

/// Records every frame of a port to a file in candump -L format, on a thread; remembers
/// the EMCY codes seen after mark_exit().
class Recorder {
 public:
  Recorder(io::LoopbackPort& port, const std::string& path) : port_(port) {
    if (!path.empty()) f_ = std::fopen(path.c_str(), "w");
    th_ = std::thread([this] { run(); });
  }
  ~Recorder() {
    stop_ = true;
    th_.join();
    if (f_ != nullptr) std::fclose(f_);
  }
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;
  void mark_exit() { after_exit_ = true; }
  [[nodiscard]] std::string emcy_after_exit(std::uint8_t node) {
    std::lock_guard<std::mutex> l(m_);
    std::string o;
    for (const auto& [n, code] : emcy_)
      if (n == node) o += (o.empty() ? "" : ",") + hex(code);
    return o.empty() ? "none" : o;
  }

 private:
  static std::string hex(unsigned v) {
    char b[16];
    std::snprintf(b, sizeof b, "0x%04X", v);
    return b;
  }
  void run() {
    canopen::CanFrame fr[64];
    while (!stop_) {
      port_.wait_readable(2'000'000);
      const std::size_t n = port_.receive(fr, 64);
      for (std::size_t i = 0; i < n; ++i) {
        const canopen::CanFrame& f = fr[i];
        if (f_ != nullptr) {
          std::fprintf(f_, "(%.6f) sim %03X#", 1e-9 * static_cast<double>(f.timestamp_ns), static_cast<unsigned>(f.id));
          for (unsigned k = 0; k < f.len; ++k) std::fprintf(f_, "%02X", f.data[k]);
          std::fputc('\n', f_);
        }
        if (after_exit_ && (f.id & 0x780) == 0x080 && f.id != 0x080 && f.len >= 2) {
          std::lock_guard<std::mutex> l(m_);
          emcy_.emplace_back(static_cast<std::uint8_t>(f.id & 0x7F),
                             static_cast<unsigned>(f.data[0] | (f.data[1] << 8)));
        }
      }
      if (f_ != nullptr && n != 0) std::fflush(f_);
    }
  }
  io::LoopbackPort& port_;
  std::FILE* f_ = nullptr;
  std::atomic<bool> stop_{false};
  std::atomic<bool> after_exit_{false};
  std::mutex m_;
  std::vector<std::pair<std::uint8_t, unsigned>> emcy_;
  std::thread th_;
};

/// The joint angles of the configuration's first pose.
model::Vec4 first_joints(const node::NodeConfig& cfg) {
  model::CartesianSample s;
  if (cfg.pose.source == node::PoseInputKind::File) {
    const config::TrajectoryFile f = config::read_trajectory_csv(cfg.pose.file);
    if (!f.samples.empty()) s = f.samples.front();
  } else if (cfg.pose.source == node::PoseInputKind::TestTrajectory) {
    s = model::test_trajectory(cfg.pose.t0);
  } else {
    s.p = model::Vec3(0.0, 0.0, -0.7556);
  }
  model::KinData kd;
  model::Vec4 q = model::Vec4::Zero();
  if (model::inverse_kinematics(cfg.robot.params, s.p, kd).ok()) q << kd.q, s.phi;
  return q;
}

/// The daemon's bus: port 0 of the loopback; owns the drives, their thread and the recorder.
class SimBus final : public io::Transport {
 public:
  explicit SimBus(const node::NodeConfig& cfg) : bus_(3, 4096), port0_(&bus_.port(0)) {
    std::vector<int> nodes;
    for (std::size_t i = 0; i < cfg.master.drive_count; ++i) nodes.push_back(cfg.master.drives[i].node_id);
    if (const std::string s = env("DELTA_SIM_NODES"); !s.empty()) {
      nodes.clear();
      for (std::size_t p = 0; p < s.size();) {
        nodes.push_back(std::atoi(s.c_str() + p));
        p = s.find(',', p);
        if (p == std::string::npos) break;
        ++p;
      }
    }
    const model::Vec4 q0 = first_joints(cfg);
    std::vector<sim::drives::InertiaAxis> axes;
    for (std::size_t i = 0; i < cfg.master.drive_count; ++i) {
      const auto& d = cfg.master.drives[i];
      bool present = false;
      for (int n : nodes) present = present || n == d.node_id;
      if (!present) continue;
      sim::drives::DriveParams p;
      p.node_id = d.node_id;
      p.cycle_period_s = 1e-9 * static_cast<double>(cfg.master.cycle_period_ns);
      p.gear_ratio = d.scaling.gear_ratio;
      p.counts_per_rev = d.scaling.counts_per_rev;
      p.direction = d.scaling.direction;
      p.internal_rate_hz = 2000.0;
      p.kv_velocity = 200.0 * (i < 3 ? 0.05 : 0.002) / (p.gear_ratio * p.gear_ratio);
      sim::drives::InertiaAxis a;
      a.inertia = i < 3 ? 0.05 : 0.002;
      a.viscous = 0.5;
      a.q0 = q0[static_cast<Eigen::Index>(i)];
      axes.push_back(a);
      params_.push_back(p);
    }
    const std::string abort = env("DELTA_SIM_SDO_ABORT");
    const std::string fault = env("DELTA_SIM_FAULT");
    for (auto& p : params_) {
      unsigned n = 0, idx = 0, code = 0;
      if (!abort.empty() && std::sscanf(abort.c_str(), "%u:%x:%x", &n, &idx, &code) == 3 && n == p.node_id) {
        p.faults.sdo_abort_index = static_cast<std::uint16_t>(idx);
        p.faults.sdo_abort_code = code;
      }
      double at = 0.0;
      if (!fault.empty() && std::sscanf(fault.c_str(), "%u:%lf", &n, &at) == 2 && n == p.node_id) p.faults.fault_at_s = at;
    }
    plant_ = std::make_unique<sim::drives::InertiaPlant>(axes.data(), axes.size());
    set_ = std::make_unique<sim::drives::DriveSet>(bus_.port(1), *plant_, params_.data(), params_.size(),
                                                   sim::drives::Advance::RealTime);
    recorder_ = std::make_unique<Recorder>(bus_.port(2), env("DELTA_SIM_CAPTURE"));
    thread_ = std::make_unique<sim::drives::DriveSetThread>(*set_);
  }
  ~SimBus() override {
    // The daemon is done with its bus: the drives run on without it for a while (their
    // heartbeat consumers would notice the master gone), then each says how it was left.
    bus_.port(0).detach();
    recorder_->mark_exit();
    const int linger = std::atoi(env("DELTA_SIM_LINGER_MS").c_str());
    if (linger > 0) std::this_thread::sleep_for(std::chrono::milliseconds(linger));
    thread_->stop();
    if (const std::string r = env("DELTA_SIM_REPORT"); !r.empty()) {
      std::ofstream f(r);
      for (std::size_t i = 0; i < set_->size(); ++i) {
        const sim::drives::SimDrive& d = set_->drive(i);
        char b[64];
        std::snprintf(b, sizeof b, "0x%08X", d.objects().hb_consumer[0]);
        f << "node " << static_cast<unsigned>(d.node_id()) << " nmt " << nmt_name(d.nmt_state()) << " cia402 "
          << canopen::cia402::state_name(d.state()) << " consumer " << b << " emcy_after_exit "
          << recorder_->emcy_after_exit(d.node_id()) << "\n";
      }
    }
    thread_.reset();
    recorder_.reset();
  }
  SimBus(const SimBus&) = delete;
  SimBus& operator=(const SimBus&) = delete;

  io::SendResult send(const canopen::CanFrame& f) noexcept override { return bus_.port(0).send(f); }
  std::size_t receive(canopen::CanFrame* out, std::size_t max) noexcept override { return bus_.port(0).receive(out, max); }
  bool wait_readable(std::int64_t timeout_ns) noexcept override { return bus_.port(0).wait_readable(timeout_ns); }
  const io::TransportStats& stats() const noexcept override { return port0_->stats(); }

 private:
  io::LoopbackBus bus_;
  io::LoopbackPort* port0_;
  std::vector<sim::drives::DriveParams> params_;
  std::unique_ptr<sim::drives::InertiaPlant> plant_;
  std::unique_ptr<sim::drives::DriveSet> set_;
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<sim::drives::DriveSetThread> thread_;
};

}  // namespace

int main(int argc, char** argv) {
  return delta::daemon::run_daemon(argc, argv, [](const delta::node::NodeConfig& cfg, std::string& error)
                                                   -> std::unique_ptr<delta::io::Transport> {
    try {
      return std::make_unique<SimBus>(cfg);
    } catch (const std::exception& e) {
      error = std::string("simulated bus: ") + e.what();
      return nullptr;
    }
  });
}
