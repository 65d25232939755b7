// delta-simdrive: simulated CiA 402 servo drives (one per node id) on a SocketCAN
// interface, moving a plant: a per-axis inertia (--plant inertia, the default) or the
// coupled delta robot (--plant delta: the rigid MuJoCo model, cranks on axes 0..2 = the
// first three nodes, the fourth axis on the fourth; sim/mujoco/delta_plant.hpp). For vcan
// tests and for trying the controller before the machine. Logs NMT and drive state changes
// and EMCYs to stderr; SIGTERM or SIGINT ends it cleanly (exit 0).
//
//   delta-simdrive --iface vcan0 --nodes 1,2,3,4 [--mode-support csp,cst] [--lockstep]
//                  [--plant inertia|delta] [--robot-config FILE.yaml] [--node-config FILE.yaml]
//                  [--payload KG] [--payload-inertia KGM2] [--initial-pose X,Y,Z] [--substeps N]
//                  [--fault-at N:T[:CODE]] [--stop-heartbeat N:T] [--reject-mode N:MODE]
//                  [--sdo-abort N:INDEX[:SUB]:CODE] [--initial-q Q1,Q2,...]
//                  [--reboot-at N:T] [--no-power N] [--signal-fault N[:CODE]] [--signal-reboot N]
//                  [--abort-connection 0..3] ...
// --signal-fault / --signal-reboot act when the process gets SIGUSR1 (a test injects the
// fault at a moment of its choosing, whatever the machine's speed).
// Times T in seconds after start, codes and indices in hex (0x...) or decimal.
//
// --node-config reads the daemon's own file: node ids, gear ratios, counts per rev,
// directions, zero offsets, rated torques and torque-offset references of the four
// drives (drives section), the SYNC period and CAN FD (bus section), and the robot
// (robot section, unless --robot-config names another file). Options given on the command
// line for the same quantities are then refused, so the two cannot disagree. --payload
// is the TRUE payload of the simulated robot (default: the robot file's
// robot.inertia.payload), whatever the controller believes.
//
// With the delta plant, one RK4 MuJoCo step of the rigid robot costs about 50-120 us of
// CPU on the development machines (more in an emulated guest), so the default 8 kHz
// internal rate needs about one core in real time: use --lockstep (exact whatever the
// speed), or --rate 4000 for real time on a busy machine. Example, for the test
// trajectory from delta-replay --ramp-in:
//   delta-simdrive --iface vcan0 --plant delta --lockstep --node-config /etc/delta-ct/robot.yaml
//                  --payload 0.5 --initial-pose 0,0,-0.6556
#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "delta/config/parse_number.hpp"
#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/config/robot.hpp"
#include "delta/io/socketcan.hpp"
#include "delta/model/dynamics.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/enable_options.hpp"
#if __has_include("delta/node/config.hpp") && defined(DELTA_SIMDRIVE_NODE_CONFIG)
#include "delta/node/config.hpp"
#define DELTA_HAVE_NODE_CONFIG 1
#endif
#if defined(DELTA_SIMDRIVE_DELTA_PLANT)
#include "delta/sim/mujoco/delta_plant.hpp"
#endif

namespace {

namespace sd = delta::sim::drives;
namespace c4 = delta::canopen::cia402;

/// --brake: the plant behind holding brakes, as a robot's motor brakes: it does not move
/// while any drive is neither in operation enabled nor quick-stopping (so a robot under
/// gravity stays where it is while the master boots and enables the drives).
class BrakedPlant final : public sd::Plant {
 public:
  explicit BrakedPlant(sd::Plant& p) : p_(p) {}
  void attach(const sd::DriveSet* set) { set_ = set; }
  [[nodiscard]] std::size_t axes() const noexcept override { return p_.axes(); }
  void step(double dt, const double* tau) noexcept override {
    if (set_ == nullptr) return;
    for (std::size_t i = 0; i < set_->size(); ++i) {
      const auto st = set_->drive(i).state();
      if (st != c4::State::OperationEnabled && st != c4::State::QuickStopActive) return;
    }
    p_.step(dt, tau);
  }
  [[nodiscard]] sd::JointState joint(std::size_t a) const noexcept override { return p_.joint(a); }
  bool set_brake(std::size_t axis, bool engaged) noexcept override { return p_.set_brake(axis, engaged); }

 private:
  sd::Plant& p_;
  const sd::DriveSet* set_ = nullptr;
};

std::atomic<bool> g_stop{false};
std::atomic<bool> g_usr1{false};
void on_signal(int) { g_stop.store(true); }
void on_usr1(int) { g_usr1.store(true); }

/// --reboot-at: node `node` power-cycles `at_ns` after start (< 0: --signal-reboot, on SIGUSR1).
struct Reboot {
  std::uint8_t node;
  std::int64_t at_ns;
  bool done;
};

/// Frames a drive emits outside the drive set's own poll (reboot, injected faults).
class BusSink final : public sd::FrameSink {
 public:
  explicit BusSink(delta::io::Transport& bus) : bus_(bus) {}
  void emit(const delta::canopen::CanFrame& f) noexcept override { (void)bus_.send(f); }

 private:
  delta::io::Transport& bus_;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  return out;
}

unsigned long number(const std::string& s, const std::string& what) {
  unsigned long v = 0;
  if (!delta::config::parse_unsigned(s, v)) throw CLI::ValidationError(what, "not a number: '" + s + "'");
  return v;
}

double seconds(const std::string& s, const std::string& what) {
  try {
    std::size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || v < 0) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw CLI::ValidationError(what, "not a time in seconds >= 0: '" + s + "'");
  }
}

std::uint32_t mode_bits(const std::string& list, const std::string& what) {
  std::uint32_t bits = 0;
  for (const auto& m : split(list, ',')) {
    if (m == "csp") bits |= c4::supported_bit(c4::kModeCsp);
    else if (m == "cst") bits |= c4::supported_bit(c4::kModeCst);
    else if (m == "csv") bits |= c4::supported_bit(c4::kModeCsv);
    else if (!m.empty()) throw CLI::ValidationError(what, "unknown mode '" + m + "' (csp, cst, csv)");
  }
  return bits;
}

struct Logger {
  struct Seen {
    delta::canopen::NmtState nmt{};
    c4::State state{};
    std::uint16_t emcy = 0;
    std::int8_t mode = 0;
  };
  std::vector<Seen> seen;
};

const char* nmt_name(delta::canopen::NmtState s) {
  switch (s) {
    case delta::canopen::NmtState::BootUp: return "boot-up";
    case delta::canopen::NmtState::Stopped: return "stopped";
    case delta::canopen::NmtState::Operational: return "operational";
    case delta::canopen::NmtState::PreOperational: return "pre-operational";
  }
  return "?";
}

void log_changes(sd::DriveSet& set, void* user) {
  auto& lg = *static_cast<Logger*>(user);
  for (std::size_t i = 0; i < set.size(); ++i) {
    const sd::SimDrive& d = set.drive(i);
    auto& s = lg.seen[i];
    if (d.nmt_state() != s.nmt) {
      spdlog::info("node {}: NMT {}", d.node_id(), nmt_name(d.nmt_state()));
      s.nmt = d.nmt_state();
    }
    if (d.mode_display() != s.mode) {
      spdlog::info("node {}: mode {}", d.node_id(), static_cast<int>(d.mode_display()));
      s.mode = d.mode_display();
    }
    if (d.state() != s.state) {
      spdlog::info("node {}: {}", d.node_id(), c4::state_name(d.state()));
      s.state = d.state();
    }
    if (d.last_emcy() != s.emcy) {
      if (d.last_emcy() != 0)
        spdlog::warn("node {}: EMCY 0x{:04X} {}", d.node_id(), d.last_emcy(),
                     delta::canopen::emcy_text(d.last_emcy()));
      s.emcy = d.last_emcy();
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Simulated CiA 402 servo drives on a SocketCAN interface"};
  std::string iface;
  std::string nodes_s = "1,2,3,4";
  std::string modes_s = "csp,cst";
  bool lockstep = false;
  bool fd = false;
  std::vector<std::string> fault_at, stop_hb, reject, sdo_abort, reboot_at, no_power, signal_fault, signal_reboot;
  sd::EnableOptions enabling;
  double period_us = 2000, rate = 8000, gear = 10, cpr = 131072, inertia = 0.05, viscous = 0,
         gravity = 0, sync_timeout = 0, duration = 0;
  unsigned rated = 3200, hb_ms = 0, window = 65536;
  int abort_connection = 3;
  std::string interp = "extrapolate";
  std::string plant_s = "inertia", robot_file, node_file, pose_s = "0,0,-0.7556", initial_q_s;
  double payload = -1.0, armature = -1.0, payload_inertia = 0.0;
  int substeps = 1;
  app.add_option("--iface", iface, "CAN interface (vcan0, can0)")->required();
  app.add_option("--nodes", nodes_s, "node ids, comma separated")->capture_default_str();
  app.add_option("--mode-support", modes_s, "modes in 0x6502 (csp,cst)")->capture_default_str();
  app.add_flag("--lockstep", lockstep, "advance the motion one cycle per SYNC instead of in real time");
  bool brake = false;
  app.add_flag("--brake", brake, "holding brakes: the plant does not move unless every drive is enabled or quick-stopping");
  app.add_flag("--axis-brakes", enabling.axis_brakes,
               "a holding brake on each drive's own axis, released when that drive is enabled (not with --brake)");
  app.add_option("--brake-release", enabling.brake_release,
                 "N:MS with --axis-brakes: node N's brake releases MS ms after it entered operation enabled");
  app.add_option("--enable-delay", enabling.enable_delay,
                 "N:MS node N takes MS ms of motion time from the enable command to operation enabled "
                 "(lock-step: MS / period SYNCs)");
  app.add_flag("--fd", fd, "CAN FD bus: accept FD frames, send TPDOs as FD frames");
  app.add_option("--fault-at", fault_at, "N:T[:CODE] node N faults T s after start with EMCY CODE (0x2310)");
  app.add_option("--stop-heartbeat", stop_hb, "N:T node N stops its heartbeat T s after start");
  app.add_option("--reject-mode", reject, "N:MODE node N does not support MODE (csp, cst)");
  app.add_option("--sdo-abort", sdo_abort, "N:INDEX[:SUB]:CODE node N aborts SDO access to the object");
  app.add_option("--reboot-at", reboot_at,
                 "N:T node N power-cycles T s after start: all objects reset, boot-up message, pre-operational");
  app.add_option("--signal-fault", signal_fault, "N[:CODE] on SIGUSR1 node N faults with EMCY CODE (0x2310)");
  app.add_option("--signal-reboot", signal_reboot, "N on SIGUSR1 node N power-cycles (as --reboot-at)");
  app.add_option("--no-power", no_power,
                 "N: node N has no mains power: every switch on faults with EMCY 0x3220 (DC link under-voltage), "
                 "so it never reaches operation enabled");
  app.add_option("--period-us", period_us,
                 "initial SYNC period 0x1006 [us]; must match the master's unless it writes 0x1006 "
                 "(lock-step advances this much per SYNC)")->capture_default_str();
  app.add_option("--rate", rate, "internal loop rate [Hz]")->capture_default_str();
  app.add_option("--abort-connection", abort_connection,
                 "initial 0x6007 of every drive: 0 no reaction to a lost node, 1 fault, 2 disable voltage, 3 quick stop")
      ->check(CLI::Range(0, 3))
      ->capture_default_str();
  app.add_option("--heartbeat-ms", hb_ms, "initial producer heartbeat 0x1017 [ms]")->capture_default_str();
  app.add_option("--gear", gear, "gear ratio, motor rev per joint rev")->capture_default_str();
  app.add_option("--counts-per-rev", cpr, "encoder counts per motor rev")->capture_default_str();
  app.add_option("--rated-mNm", rated, "rated motor torque 0x6076 [mN m]")->capture_default_str();
  app.add_option("--following-window", window, "initial 0x6065 [counts]")->capture_default_str();
  app.add_option("--inertia", inertia, "joint-side inertia per axis [kg m^2]")->capture_default_str();
  app.add_option("--viscous", viscous, "viscous friction per axis [N m s/rad]")->capture_default_str();
  app.add_option("--gravity", gravity, "gravity torque amplitude G cos(q) [N m]")->capture_default_str();
  app.add_option("--sync-timeout", sync_timeout, "fault 0x8700 after this many missing SYNC periods (0 off)");
  app.add_option("--interpolation", interp,
                 "initial CSP interpolation 0x60C0: hold, linear, extrapolate, cubic (with --node-config: hold "
                 "for the drives it configures as hold, which get no 0x60C0)")
      ->capture_default_str();
  app.add_option("--duration", duration, "exit after this many seconds (0: run until SIGTERM)");
  app.add_option("--plant", plant_s, "inertia: one inertia per axis; delta: the rigid MuJoCo robot (4 nodes)")
      ->check(CLI::IsMember({"inertia", "delta"}))->capture_default_str();
  app.add_option("--robot-config", robot_file, "YAML with the robot section (delta plant; default: the report's)");
  app.add_option("--node-config", node_file,
                 "the daemon's YAML: drives (ids, units, torques), bus (period, FD) and robot from it");
  app.add_option("--payload", payload, "TRUE payload of the delta plant [kg] (default: robot.inertia.payload)");
  app.add_option("--payload-inertia", payload_inertia,
                 "delta plant: payload inertia about the shaft, added to the fourth axis [kg m^2]")
      ->capture_default_str();
  app.add_option("--initial-pose", pose_s, "delta plant: platform position at start X,Y,Z [m]")->capture_default_str();
  app.add_option("--initial-q", initial_q_s,
                 "inertia plant: joint angles at start Q1,Q2,... [rad], one per drive (default 0)");
  app.add_option("--substeps", substeps, "delta plant: MuJoCo steps per drive substep")->capture_default_str();
  app.add_option("--armature", armature,
                 "delta plant: reflected motor inertia per crank, joint side [kg m^2] (default: robot Theta_motor)");

  std::vector<sd::DriveParams> params;
  std::vector<sd::InertiaAxis> axes;
  std::vector<Reboot> reboots;
  std::vector<std::uint8_t> unpowered;
  std::vector<std::pair<std::uint8_t, std::uint16_t>> on_usr1_faults;  ///< node, EMCY code
  delta::model::Params robot = delta::model::default_params();
  delta::model::Vec3 p0(0.0, 0.0, -0.7556);
  const bool delta_plant = [&] {
    for (int i = 1; i + 1 < argc; ++i)
      if (std::string(argv[i]) == "--plant" && std::string(argv[i + 1]) == "delta") return true;
    return false;
  }();
  try {
    app.parse(argc, argv);
#ifndef DELTA_HAVE_NODE_CONFIG
    if (!node_file.empty()) throw CLI::ValidationError("--node-config", "built without the node configuration");
#endif
    if (!node_file.empty()) {
      for (const char* o : {"--nodes", "--gear", "--counts-per-rev", "--period-us", "--fd"})
        if (app.count(o) > 0)
          throw CLI::ValidationError(o, "comes from --node-config; give one or the other");
    }
    if (!delta_plant) {
      for (const char* o : {"--robot-config", "--payload", "--payload-inertia", "--initial-pose", "--substeps",
                            "--armature"})
        if (app.count(o) > 0) throw CLI::ValidationError(o, "only with --plant delta");
    } else {
      for (const char* o : {"--inertia", "--gravity"})
        if (app.count(o) > 0) throw CLI::ValidationError(o, "only with --plant inertia");
      const auto v = split(pose_s, ',');
      if (v.size() != 3) throw CLI::ValidationError("--initial-pose", "X,Y,Z in metres");
      for (int k = 0; k < 3; ++k) {
        try {
          p0[k] = std::stod(v[static_cast<std::size_t>(k)]);
        } catch (const std::exception&) {
          throw CLI::ValidationError("--initial-pose", "X,Y,Z in metres, not '" + pose_s + "'");
        }
      }
    }
    const std::uint32_t modes = mode_bits(modes_s, "--mode-support");
    sd::CspInterpolation ip = sd::CspInterpolation::Extrapolate;
    if (interp == "hold") ip = sd::CspInterpolation::Hold;
    else if (interp == "linear") ip = sd::CspInterpolation::Linear;
    else if (interp == "cubic") ip = sd::CspInterpolation::Cubic;
    else if (interp != "extrapolate") throw CLI::ValidationError("--interpolation", "hold, linear, extrapolate or cubic");
    if (!(period_us > 0) || !(rate > 0) || !(gear > 0) || !(cpr > 0) || !(inertia > 0) || rated == 0)
      throw CLI::ValidationError("parameters", "period, rate, gear, counts, inertia and rated torque must be > 0");
    std::map<unsigned, std::size_t> by_node;
    for (const auto& n : split(nodes_s, ',')) {
      const auto id = number(n, "--nodes");
      if (id < 1 || id > 127 || by_node.count(static_cast<unsigned>(id)))
        throw CLI::ValidationError("--nodes", "node ids 1..127, each once: '" + n + "'");
      if (params.size() == sd::DriveSet::kMaxDrives)
        throw CLI::ValidationError("--nodes", "at most 8 drives");
      sd::DriveParams p;
      p.node_id = static_cast<std::uint8_t>(id);
      p.supported_modes = modes;
      p.cycle_period_s = period_us * 1e-6;
      p.internal_rate_hz = rate;
      p.heartbeat_producer_ms = static_cast<std::uint16_t>(hb_ms);
      p.gear_ratio = gear;
      p.counts_per_rev = cpr;
      p.rated_torque_mNm = rated;
      p.following_error_window = window;
      p.sync_timeout_periods = sync_timeout;
      p.fd_pdos = fd;
      p.interpolation = ip;
      p.abort_connection_option = static_cast<std::int16_t>(abort_connection);
      // loop gains scaled to the reflected inertia (velocity loop about 160 Hz)
      p.kv_velocity = 1000.0 * inertia / (gear * gear);
      by_node[static_cast<unsigned>(id)] = params.size();
      params.push_back(p);
      sd::InertiaAxis ax;
      ax.inertia = inertia;
      ax.viscous = viscous;
      ax.gravity_torque = gravity;
      axes.push_back(ax);
    }
    auto node_of = [&](const std::string& s, const std::string& what) -> sd::DriveParams& {
      const auto id = static_cast<unsigned>(number(s, what));
      const auto it = by_node.find(id);
      if (it == by_node.end()) throw CLI::ValidationError(what, "node " + s + " is not in --nodes");
      return params[it->second];
    };
    for (const auto& f : fault_at) {
      const auto v = split(f, ':');
      if (v.size() < 2 || v.size() > 3) throw CLI::ValidationError("--fault-at", "N:T[:CODE]");
      auto& p = node_of(v[0], "--fault-at");
      p.faults.fault_at_s = seconds(v[1], "--fault-at");
      if (v.size() == 3) p.faults.fault_code = static_cast<std::uint16_t>(number(v[2], "--fault-at"));
    }
    for (const auto& f : stop_hb) {
      const auto v = split(f, ':');
      if (v.size() != 2) throw CLI::ValidationError("--stop-heartbeat", "N:T");
      node_of(v[0], "--stop-heartbeat").faults.stop_heartbeat_at_s = seconds(v[1], "--stop-heartbeat");
    }
    for (const auto& f : reject) {
      const auto v = split(f, ':');
      if (v.size() != 2) throw CLI::ValidationError("--reject-mode", "N:MODE");
      node_of(v[0], "--reject-mode").supported_modes &= ~mode_bits(v[1], "--reject-mode");
    }
    for (const auto& f : sdo_abort) {
      const auto v = split(f, ':');
      if (v.size() != 3 && v.size() != 4) throw CLI::ValidationError("--sdo-abort", "N:INDEX[:SUB]:CODE");
      auto& p = node_of(v[0], "--sdo-abort");
      p.faults.sdo_abort_index = static_cast<std::uint16_t>(number(v[1], "--sdo-abort"));
      p.faults.sdo_abort_sub = v.size() == 4 ? static_cast<std::uint8_t>(number(v[2], "--sdo-abort")) : 0xFF;
      p.faults.sdo_abort_code = static_cast<std::uint32_t>(number(v.back(), "--sdo-abort"));
    }
    for (const auto& f : reboot_at) {
      const auto v = split(f, ':');
      if (v.size() != 2) throw CLI::ValidationError("--reboot-at", "N:T");
      const auto& p = node_of(v[0], "--reboot-at");
      reboots.push_back(Reboot{p.node_id, static_cast<std::int64_t>(seconds(v[1], "--reboot-at") * 1e9), false});
    }
    for (const auto& f : no_power) unpowered.push_back(node_of(f, "--no-power").node_id);
    for (const auto& f : signal_fault) {
      const auto v = split(f, ':');
      if (v.empty() || v.size() > 2) throw CLI::ValidationError("--signal-fault", "N[:CODE]");
      on_usr1_faults.emplace_back(node_of(v[0], "--signal-fault").node_id,
                                  v.size() == 2 ? static_cast<std::uint16_t>(number(v[1], "--signal-fault")) : 0x2310);
    }
    for (const auto& f : signal_reboot)
      reboots.push_back(Reboot{node_of(f, "--signal-reboot").node_id, -1, false});
#ifdef DELTA_HAVE_NODE_CONFIG
    if (!node_file.empty()) {
      // The daemon's drives, one simulated drive each, in the daemon's order.
      const delta::node::NodeConfig nc = delta::node::load_node_config(node_file);
      if (robot_file.empty()) robot = nc.robot.params;
      std::vector<sd::DriveParams> from_file;
      for (std::size_t i = 0; i < nc.master.drive_count; ++i) {
        const auto& dc = nc.master.drives[i];
        const auto& sc = dc.scaling;
        sd::DriveParams p = params.front();
        p.node_id = dc.node_id;
        p.cycle_period_s = static_cast<double>(nc.master.cycle_period_ns) * 1e-9;
        p.fd_pdos = nc.master.fd;
        p.gear_ratio = sc.gear_ratio;
        p.counts_per_rev = sc.counts_per_rev;
        p.direction = sc.direction;
        p.zero_offset_counts = static_cast<std::int32_t>(std::lround(
            -sc.direction * sc.zero_offset_rad * sc.gear_ratio * sc.counts_per_rev / (2.0 * M_PI)));
        if (sc.rated_torque_mNm > 0.0) p.rated_torque_mNm = static_cast<std::uint32_t>(std::lround(sc.rated_torque_mNm));
        p.torque_offset_ref_mNm = static_cast<std::uint32_t>(std::lround(sc.torque_offset_reference_mNm));
        if (sc.velocity_units_per_count_s != 1.0)
          throw CLI::ValidationError("--node-config", "drive " + std::to_string(dc.node_id) +
                                                          ": the simulated drives report velocity in counts/s "
                                                          "(velocity_units_per_count_s 1)");
        p.kv_velocity = 1000.0 * inertia / (p.gear_ratio * p.gear_ratio);
        // a drive the node treats as not interpolating is one: the node writes it no 0x60C0
        if (app.count("--interpolation") == 0 && i < delta::control::kDrives &&
            nc.control.interpolation[i] == delta::control::CspInterpolation::Hold)
          p.interpolation = sd::CspInterpolation::Hold;
        from_file.push_back(p);
      }
      // fault options were matched to --nodes' defaults above: carry them over by node id
      for (auto& p : from_file)
        for (const auto& q : params)
          if (q.node_id == p.node_id) {
            p.faults = q.faults;
            p.supported_modes = q.supported_modes;
          }
      params = std::move(from_file);
      fd = nc.master.fd;
      period_us = static_cast<double>(nc.master.cycle_period_ns) * 1e-3;
    }
#endif
    // Enabling and brakes, by node id of the drives as finally set up.
    if (enabling.axis_brakes && brake)
      throw CLI::ValidationError("--axis-brakes", "one of --brake (the whole robot) or --axis-brakes");
    const std::string eerr = sd::apply_enable_options(enabling, params.data(), params.size());
    if (!eerr.empty()) throw CLI::ValidationError("enabling", eerr);
    if (!robot_file.empty()) robot = delta::config::load_robot_config(robot_file).params;
    if (!initial_q_s.empty()) {
      if (delta_plant) throw CLI::ValidationError("--initial-q", "only with --plant inertia (--initial-pose)");
      const auto v = split(initial_q_s, ',');
      if (v.size() != params.size() || v.size() > axes.size())
        throw CLI::ValidationError("--initial-q", "one angle per drive (" + std::to_string(params.size()) + ")");
      for (std::size_t k = 0; k < v.size(); ++k) {
        try {
          std::size_t used = 0;
          axes[k].q0 = std::stod(v[k], &used);
          if (used != v[k].size() || !std::isfinite(axes[k].q0)) throw std::invalid_argument(v[k]);
        } catch (const std::exception&) {
          throw CLI::ValidationError("--initial-q", "angles in radians, not '" + initial_q_s + "'");
        }
      }
    }
    if (delta_plant && params.size() != 4)
      throw CLI::ValidationError("--plant", "the delta plant has four axes: give four drives");
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "delta-simdrive: %s\n", e.what());
    return 2;
  }

  auto logger = spdlog::stderr_color_mt("simdrive");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%H:%M:%S.%e delta-simdrive %^%l%$: %v");

  std::unique_ptr<sd::Plant> plant;
#ifdef DELTA_SIMDRIVE_DELTA_PLANT
  delta::sim::mujoco::DeltaPlant* dplant = nullptr;
#endif
  if (delta_plant) {
#ifdef DELTA_SIMDRIVE_DELTA_PLANT
    namespace mj = delta::sim::mujoco;
    mj::DeltaPlantOptions po;
    po.payload = payload >= 0.0 ? payload : robot.raw.inertia.payload;
    po.initial_pose = p0;
    po.payload_inertia_phi = payload_inertia;
    po.substeps = substeps;
    po.viscous = {viscous, viscous, viscous, viscous};
    if (armature >= 0.0) po.crank_armature = {armature, armature, armature};
    std::string perr;
    auto dp = mj::DeltaPlant::create(robot, po, perr);
    if (!dp) {
      spdlog::error("delta plant: {}", perr);
      return 2;
    }
    // Velocity loop gains scaled to each axis' inertia at the start pose (joint side:
    // the controller model's mass matrix diagonal, the fourth axis' J_phi).
    delta::model::KinData kd;
    delta::model::Mat3 M;
    delta::model::Vec3 h;
    const bool ok = delta::model::inverse_kinematics(robot, p0, kd).ok() &&
                    delta::model::differential_kinematics(robot, delta::model::Vec3::Zero(),
                                                          delta::model::Vec3::Zero(), kd).ok() &&
                    delta::model::joint_space_model(
                        robot, delta::model::mass_model(robot, delta::model::Reduction::Full, po.payload, p0), kd, M, h)
                        .ok();
    for (std::size_t i = 0; i < 4; ++i) {
      const double J = i < 3 ? (ok ? M(static_cast<int>(i), static_cast<int>(i)) : 0.05) +
                                   (armature >= 0.0 ? armature - robot.raw.inertia.Theta_motor : 0.0)
                             : dp->phi_inertia();
      params[i].kv_velocity = 1000.0 * J / (params[i].gear_ratio * params[i].gear_ratio);
    }
    spdlog::info("delta plant: rigid MuJoCo robot at ({}, {}, {}) m, true payload {} kg, {} MuJoCo step(s) per "
                 "substep, J_phi {} kg m^2",
                 p0.x(), p0.y(), p0.z(), po.payload, substeps, dp->phi_inertia());
    dplant = dp.get();
    plant = std::move(dp);
#else
    spdlog::error("--plant delta: built without MuJoCo");
    return 2;
#endif
  } else {
    plant = std::make_unique<sd::InertiaPlant>(axes.data(), axes.size());
  }
  delta::io::SocketCanOptions opt;
  opt.interface = iface;
  opt.fd = fd;
  std::string err;
  auto bus = delta::io::SocketCanTransport::open(opt, err);
  if (!bus) {
    spdlog::error("{}", err);
    return 1;
  }
  BrakedPlant braked(*plant);
  sd::DriveSet set(*bus, brake ? static_cast<sd::Plant&>(braked) : *plant, params.data(), params.size(),
                   lockstep ? sd::Advance::LockStep : sd::Advance::RealTime);
  braked.attach(&set);
  if (!set.brakes_supported()) {
    spdlog::error("--axis-brakes: this plant has no brakes");
    return 2;
  }
  for (const auto& p : params) {
    if (p.enable_delay_s > 0.0)
      spdlog::info("node {}: operation enabled {} ms after the enable command", p.node_id, 1e3 * p.enable_delay_s);
    if (p.brake)
      spdlog::info("node {}: holding brake on its axis, released {} ms after operation enabled", p.node_id,
                   1e3 * p.brake_release_s);
  }
  std::string list;
  for (const auto& p : params) list += (list.empty() ? "" : ",") + std::to_string(p.node_id);
  spdlog::info("{}: nodes {} ({} substeps of {:.1f} us per {:.0f} us cycle, {})", iface, list,
               set.substeps_per_cycle(), set.substep_s() * 1e6, period_us,
               lockstep ? "lock-step: one cycle per SYNC" : "real time");
  for (const auto& r : reboots)
    if (r.at_ns >= 0) spdlog::info("node {}: will power-cycle at {} s", r.node, 1e-9 * static_cast<double>(r.at_ns));
    else spdlog::info("node {}: will power-cycle on SIGUSR1", r.node);
  for (const auto& [n, code] : on_usr1_faults) spdlog::info("node {}: will fault with EMCY 0x{:04X} on SIGUSR1", n, code);
  for (const auto n : unpowered) spdlog::info("node {}: no mains power (faults 0x3220 on switch on)", n);
  for (const auto& p : params) {
    if (p.faults.fault_at_s >= 0)
      spdlog::info("node {}: will fault with EMCY 0x{:04X} at {} s", p.node_id, p.faults.fault_code,
                   p.faults.fault_at_s);
    if (p.faults.stop_heartbeat_at_s >= 0)
      spdlog::info("node {}: will stop its heartbeat at {} s", p.node_id, p.faults.stop_heartbeat_at_s);
    if (p.faults.sdo_abort_index != 0)
      spdlog::info("node {}: aborts SDO 0x{:04X} with 0x{:08X}", p.node_id, p.faults.sdo_abort_index,
                   p.faults.sdo_abort_code);
    spdlog::info("node {}: supported modes 0x{:08X}", p.node_id, p.supported_modes);
  }

  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::signal(SIGUSR1, on_usr1);
  Logger lg;
  lg.seen.resize(set.size());
  BusSink sink(*bus);
  struct Ctx {
    Logger* lg;
    std::int64_t end_ns;
    const sd::Plant* plant;
    int plant_status;
    std::int64_t start_ns;
    std::vector<Reboot>* reboots;
    const std::vector<std::uint8_t>* unpowered;
    BusSink* sink;
    const std::vector<std::pair<std::uint8_t, std::uint16_t>>* usr1_faults;
    bool usr1_done;
  } ctx{&lg, 0, plant.get(), 0, sd::monotonic_ns(), &reboots, &unpowered, &sink, &on_usr1_faults, false};
  if (duration > 0) ctx.end_ns = sd::monotonic_ns() + static_cast<std::int64_t>(duration * 1e9);
  sd::run(set, g_stop, [](sd::DriveSet& s, void* u) {
    auto* c = static_cast<Ctx*>(u);
    const std::int64_t now = sd::monotonic_ns();
    const bool usr1 = !c->usr1_done && g_usr1.load();
    if (usr1) c->usr1_done = true;
    for (std::size_t i = 0; i < s.size(); ++i) {
      sd::SimDrive& d = s.drive(i);
      if (usr1)
        for (const auto& [n, code] : *c->usr1_faults)
          if (n == d.node_id()) {
            spdlog::warn("node {}: fault 0x{:04X} on SIGUSR1", n, code);
            d.raise_fault(code, 0x01, *c->sink);
          }
      for (auto& r : *c->reboots)
        if (!r.done && r.node == d.node_id() &&
            (r.at_ns >= 0 ? now - c->start_ns >= r.at_ns : usr1)) {
          // a power cycle: what NMT reset node does, without the NMT frame on the bus
          r.done = true;
          spdlog::warn("node {}: power cycle", d.node_id());
          (void)d.handle(delta::canopen::make_nmt(delta::canopen::NmtCommand::ResetNode, d.node_id()), now, *c->sink);
        }
      for (const auto n : *c->unpowered)
        if (n == d.node_id() && (d.state() == c4::State::SwitchedOn || d.state() == c4::State::OperationEnabled))
          d.raise_fault(0x3220, 0x05, *c->sink);  // generic + voltage
    }
    log_changes(s, c->lg);
#ifdef DELTA_SIMDRIVE_DELTA_PLANT
    if (const auto* dp = dynamic_cast<const delta::sim::mujoco::DeltaPlant*>(c->plant)) {
      const int st = static_cast<int>(dp->status());
      if (st != c->plant_status) {
        spdlog::warn("delta plant: {}", delta::sim::mujoco::describe(dp->status()));
        c->plant_status = st;
      }
    }
#endif
    if (c->end_ns != 0 && sd::monotonic_ns() >= c->end_ns) g_stop.store(true);
  }, &ctx);
  spdlog::info("stopping: {} substeps, {} lock-step cycles, {} overrun substeps, {} frames not sent",
               set.substeps(), set.cycles(), set.overruns(), set.tx_dropped());
#ifdef DELTA_SIMDRIVE_DELTA_PLANT
  if (dplant != nullptr) {
    const delta::model::Vec3 p = dplant->platform_position();
    spdlog::info("delta plant: {:.6f} s simulated, platform at ({:.9f}, {:.9f}, {:.9f}) m, constraint drift {:.3g} m, {}",
                 dplant->time(), p.x(), p.y(), p.z(), dplant->constraint_drift(), describe(dplant->status()));
  }
#endif
  return 0;
}
