// delta-simdrive: simulated CiA 402 servo drives (one per node id) with a per-axis
// inertia plant, on a SocketCAN interface. For vcan tests and for trying the controller
// before the machine. Logs NMT and drive state changes and EMCYs to stderr; SIGTERM or
// SIGINT ends it cleanly (exit 0).
//
//   delta-simdrive --iface vcan0 --nodes 1,2,3,4 [--mode-support csp,cst] [--lockstep]
//                  [--fault-at N:T[:CODE]] [--stop-heartbeat N:T] [--reject-mode N:MODE]
//                  [--sdo-abort N:INDEX[:SUB]:CODE] ...
// Times T in seconds after start, codes and indices in hex (0x...) or decimal.
#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/io/socketcan.hpp"
#include "delta/sim/drives/drive_set.hpp"

namespace {

namespace sd = delta::sim::drives;
namespace c4 = delta::canopen::cia402;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  return out;
}

unsigned long number(const std::string& s, const std::string& what) {
  try {
    std::size_t used = 0;
    const unsigned long v = std::stoul(s, &used, 0);
    if (used != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw CLI::ValidationError(what, "not a number: '" + s + "'");
  }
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
  std::vector<std::string> fault_at, stop_hb, reject, sdo_abort;
  double period_us = 2000, rate = 8000, gear = 10, cpr = 131072, inertia = 0.05, viscous = 0,
         gravity = 0, sync_timeout = 0, duration = 0;
  unsigned rated = 3200, hb_ms = 0, window = 65536;
  std::string interp = "extrapolate";
  app.add_option("--iface", iface, "CAN interface (vcan0, can0)")->required();
  app.add_option("--nodes", nodes_s, "node ids, comma separated")->capture_default_str();
  app.add_option("--mode-support", modes_s, "modes in 0x6502 (csp,cst)")->capture_default_str();
  app.add_flag("--lockstep", lockstep, "advance the motion one cycle per SYNC instead of in real time");
  app.add_flag("--fd", fd, "CAN FD bus: accept FD frames, send TPDOs as FD frames");
  app.add_option("--fault-at", fault_at, "N:T[:CODE] node N faults T s after start with EMCY CODE (0x2310)");
  app.add_option("--stop-heartbeat", stop_hb, "N:T node N stops its heartbeat T s after start");
  app.add_option("--reject-mode", reject, "N:MODE node N does not support MODE (csp, cst)");
  app.add_option("--sdo-abort", sdo_abort, "N:INDEX[:SUB]:CODE node N aborts SDO access to the object");
  app.add_option("--period-us", period_us,
                 "initial SYNC period 0x1006 [us]; must match the master's unless it writes 0x1006 "
                 "(lock-step advances this much per SYNC)")->capture_default_str();
  app.add_option("--rate", rate, "internal loop rate [Hz]")->capture_default_str();
  app.add_option("--heartbeat-ms", hb_ms, "initial producer heartbeat 0x1017 [ms]")->capture_default_str();
  app.add_option("--gear", gear, "gear ratio, motor rev per joint rev")->capture_default_str();
  app.add_option("--counts-per-rev", cpr, "encoder counts per motor rev")->capture_default_str();
  app.add_option("--rated-mNm", rated, "rated motor torque 0x6076 [mN m]")->capture_default_str();
  app.add_option("--following-window", window, "initial 0x6065 [counts]")->capture_default_str();
  app.add_option("--inertia", inertia, "joint-side inertia per axis [kg m^2]")->capture_default_str();
  app.add_option("--viscous", viscous, "viscous friction per axis [N m s/rad]")->capture_default_str();
  app.add_option("--gravity", gravity, "gravity torque amplitude G cos(q) [N m]")->capture_default_str();
  app.add_option("--sync-timeout", sync_timeout, "fault 0x8700 after this many missing SYNC periods (0 off)");
  app.add_option("--interpolation", interp, "CSP interpolation: hold, linear, extrapolate")->capture_default_str();
  app.add_option("--duration", duration, "exit after this many seconds (0: run until SIGTERM)");

  std::vector<sd::DriveParams> params;
  std::vector<sd::InertiaAxis> axes;
  try {
    app.parse(argc, argv);
    const std::uint32_t modes = mode_bits(modes_s, "--mode-support");
    sd::CspInterpolation ip = sd::CspInterpolation::Extrapolate;
    if (interp == "hold") ip = sd::CspInterpolation::Hold;
    else if (interp == "linear") ip = sd::CspInterpolation::Linear;
    else if (interp != "extrapolate") throw CLI::ValidationError("--interpolation", "hold, linear or extrapolate");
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
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  auto logger = spdlog::stderr_color_mt("simdrive");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%H:%M:%S.%e delta-simdrive %^%l%$: %v");

  delta::io::SocketCanOptions opt;
  opt.interface = iface;
  opt.fd = fd;
  std::string err;
  auto bus = delta::io::SocketCanTransport::open(opt, err);
  if (!bus) {
    spdlog::error("{}", err);
    return 1;
  }
  sd::InertiaPlant plant(axes.data(), axes.size());
  sd::DriveSet set(*bus, plant, params.data(), params.size(),
                   lockstep ? sd::Advance::LockStep : sd::Advance::RealTime);
  std::string list;
  for (const auto& p : params) list += (list.empty() ? "" : ",") + std::to_string(p.node_id);
  spdlog::info("{}: nodes {} ({} substeps of {:.1f} us per {:.0f} us cycle, {})", iface, list,
               set.substeps_per_cycle(), set.substep_s() * 1e6, period_us,
               lockstep ? "lock-step: one cycle per SYNC" : "real time");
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
  Logger lg;
  lg.seen.resize(set.size());
  struct Ctx {
    Logger* lg;
    std::int64_t end_ns;
  } ctx{&lg, 0};
  if (duration > 0) ctx.end_ns = sd::monotonic_ns() + static_cast<std::int64_t>(duration * 1e9);
  sd::run(set, g_stop, [](sd::DriveSet& s, void* u) {
    auto* c = static_cast<Ctx*>(u);
    log_changes(s, c->lg);
    if (c->end_ns != 0 && sd::monotonic_ns() >= c->end_ns) g_stop.store(true);
  }, &ctx);
  spdlog::info("stopping: {} substeps, {} lock-step cycles, {} overrun substeps, {} frames not sent",
               set.substeps(), set.cycles(), set.overruns(), set.tx_dropped());
  return 0;
}
