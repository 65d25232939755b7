// delta-busload: bus load per control cycle, from the same functions the master uses to
// refuse an overloaded configuration (canopen/master.hpp, canopen/busload.hpp). Worst-case
// bit stuffing throughout; event-driven PDOs at their highest rate ("worst case") and as a
// steady stream of setpoints carries them ("streaming").
//
//   delta-busload                      the standard table (4 drives, classic 1 Mbit/s and
//                                      CAN FD 1/5 Mbit/s, the PDO presets, 250..2000 Hz)
//   delta-busload --drives 4 --interp 1 --interp-len 8 --ceiling 0.8 --markdown
//   delta-busload --config ROBOT.yaml  the budget of that configuration, frame by frame,
//                                      from its actual mapping (what deltactd checks at start)
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "delta/canopen/master.hpp"
#include "delta/node/config.hpp"

using namespace delta::canopen;

namespace {

struct Variant {
  const char* name;
  std::int8_t mode;
  bool preset;        ///< a drives[].pdo preset; else packed12
  PdoPreset p;
};

/// "CSP+offsets 12 B" (CAN FD only, for comparison): one RPDO (controlword, target position,
/// velocity and torque offsets) and one TPDO (statusword, position, velocity and torque
/// actual), 12 bytes each.
PdoLayout packed12(bool fd) {
  PdoLayout l = pdo_preset_layout(PdoPreset::CspOffsets, fd, 0);
  l.rpdo[0].map.add(0x60B1, 0, 32);
  l.rpdo[0].map.add(0x60B2, 0, 16);
  l.tpdo[0].map.add(0x606C, 0, 32);
  l.tpdo[0].map.add(0x6077, 0, 16);
  l.rpdo[1].enabled = false;
  l.tpdo[1].enabled = false;
  return l;
}

MasterConfig make_config(const Variant& v, bool fd, std::uint32_t data_bps, unsigned hz, unsigned drives,
                         unsigned interp, unsigned interp_len, unsigned hb_ms) {
  MasterConfig c;
  c.fd = fd;
  c.bus = {1'000'000, fd ? data_bps : 0};
  c.cycle_period_ns = static_cast<std::int64_t>(1e9 / hz);
  c.heartbeat_period_ms = static_cast<std::uint16_t>(hb_ms);
  c.interpolator_frames = interp;
  c.interpolator_len = static_cast<std::uint8_t>(interp_len);
  c.drive_count = drives;
  for (unsigned i = 0; i < drives; ++i) {
    DriveConfig d = default_drive_config(static_cast<std::uint8_t>(i + 1), v.mode, fd);
    d.producer_heartbeat_ms = static_cast<std::uint16_t>(hb_ms);
    d.set_pdo_layout(v.preset ? pdo_preset_layout(v.p, fd, c.cycle_period_ns) : packed12(fd));
    c.drives[i] = d;
  }
  return c;
}

const char* kind(std::uint8_t type) {
  if (is_event_driven(type)) return "event";
  return "sync";
}

/// The budget of one configuration, PDO by PDO.
int print_config(const std::string& path) {
  delta::node::NodeConfig cfg;
  try {
    cfg = delta::node::load_node_config(path);
  } catch (const delta::config::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  const MasterConfig& m = cfg.master;
  const BusLoad worst = bus_load(m), steady = bus_load_streaming(m);
  const double T = static_cast<double>(m.cycle_period_ns) * 1e-9;
  std::printf("%s: %zu drives every %.0f us on %s (%u bit/s%s), SYNC %s\n", path.c_str(), m.drive_count, T * 1e6,
              m.fd ? "CAN FD" : "classic CAN", m.bus.nominal_bps,
              m.fd ? (", data " + std::to_string(m.bus.data_bps) + " bit/s").c_str() : "",
              m.sync_producer ? "producer" : "consumer");
  std::printf("%-8s %-6s %6s %5s %6s %6s %11s %15s\n", "drive", "PDO", "COB-ID", "bytes", "type", "kind",
              "worst/cycle", "streaming/cycle");
  for (std::size_t i = 0; i < m.drive_count; ++i) {
    const DriveConfig& d = m.drives[i];
    for (const PdoDir dir : {PdoDir::Rx, PdoDir::Tx}) {
      const auto& slots = dir == PdoDir::Rx ? d.rpdo : d.tpdo;
      for (unsigned k = 0; k < 4; ++k) {
        if (!slots[k].enabled) continue;
        // One drive, one PDO: its share of the budget, both cases.
        MasterConfig one = m;
        one.drive_count = 1;
        one.drives[0] = d;
        one.drives[0].rpdo = {};
        one.drives[0].tpdo = {};
        (dir == PdoDir::Rx ? one.drives[0].rpdo : one.drives[0].tpdo)[k] = slots[k];
        one.drives[0].producer_heartbeat_ms = 0;
        one.heartbeat_period_ms = 0;
        one.interpolator_frames = 0;
        const CycleTraffic w = cycle_traffic(one, LoadCase::WorstCase), s = cycle_traffic(one, LoadCase::Streaming);
        const double nw = w.count > 1 ? w.frames[1].per_cycle : 0.0;  // frames[0] is the SYNC
        const double ns = s.count > 1 ? s.frames[1].per_cycle : 0.0;
        std::printf("%-8s %cPDO%u  0x%03X %5u %6u %6s %11.3f %15.3f\n", cfg.drive_names[i].c_str(),
                    dir == PdoDir::Rx ? 'R' : 'T', k + 1, pdo_cob_id(dir, k + 1, d.node_id),
                    static_cast<unsigned>(slots[k].map.length()), static_cast<unsigned>(slots[k].transmission_type),
                    kind(slots[k].transmission_type), nw, ns);
      }
    }
  }
  std::printf("\nframes per cycle: worst case %.3f, streaming %.3f (SYNC, PDOs, heartbeats amortised, %u interpolator frames)\n",
              worst.frames, steady.frames, m.interpolator_frames);
  std::printf("bus load: worst case %.1f %% (%.1f us of the %.1f us cycle), streaming %.1f %% (%.1f us); ceiling %.1f %%: %s\n",
              100.0 * worst.load, 1e6 * worst.busy_s, 1e6 * worst.cycle_s, 100.0 * steady.load, 1e6 * steady.busy_s,
              100.0 * m.bus_load_ceiling, worst.load <= m.bus_load_ceiling ? "fits" : "refused");
  return worst.load <= m.bus_load_ceiling ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"CAN bus load per control cycle (worst-case bit stuffing) for the PDO presets or a configuration"};
  unsigned drives = 4, interp = 0, interp_len = 8, hb_ms = 100;
  double ceiling = 0.8;
  bool markdown = false;
  std::string config;
  std::vector<unsigned> rates{250, 500, 1000, 2000};
  app.add_option("--config", config, "a node configuration (YAML): its budget PDO by PDO, exit 1 above its ceiling");
  app.add_option("--drives", drives, "number of drives")->check(CLI::Range(1u, static_cast<unsigned>(kMaxDrives)));
  app.add_option("--interp", interp, "interpolator frames per cycle sharing the bus");
  app.add_option("--interp-len", interp_len, "interpolator frame length in bytes")->check(CLI::Range(0u, 64u));
  app.add_option("--heartbeat-ms", hb_ms, "heartbeat period of master and drives (0 = off)");
  app.add_option("--ceiling", ceiling, "refusal threshold as a fraction of the cycle");
  app.add_option("--rates", rates, "cycle rates in Hz");
  app.add_flag("--markdown", markdown, "print a Markdown table");
  CLI11_PARSE(app, argc, argv);
  if (!config.empty()) return print_config(config);

  struct Bus {
    const char* name;
    bool fd;
    std::uint32_t data_bps;
  };
  const Bus buses[] = {{"classic 1 Mbit/s", false, 0}, {"FD 1/5 Mbit/s", true, 5'000'000}};
  const Variant variants[] = {{"csp_offsets", 8, true, PdoPreset::CspOffsets},
                              {"cst", 10, true, PdoPreset::Cst},
                              {"csp_torque8", 8, true, PdoPreset::CspTorque8},
                              {"csp_velocity8", 8, true, PdoPreset::CspVelocity8},
                              {"CSP+offsets 12 B", 8, false, PdoPreset::CspOffsets}};

  if (markdown) {
    std::printf("| bus | layout | rate [Hz] | frames/cycle | bits nominal | bits data | busy [us] | cycle [us] | load [%%] | streaming [%%] | fits %.0f %% |\n",
                100.0 * ceiling);
    std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
  } else {
    std::printf("%-17s %-17s %6s %8s %9s %9s %9s %9s %8s %9s  %s\n", "bus", "layout", "Hz", "frames", "bits-nom",
                "bits-data", "busy-us", "cycle-us", "load-%", "stream-%", "fits");
  }
  for (const Bus& b : buses)
    for (const Variant& v : variants) {
      if (!v.preset && !b.fd) continue;  // 12-byte PDOs need FD
      for (unsigned hz : rates) {
        if (hz == 0) continue;
        const MasterConfig c = make_config(v, b.fd, b.data_bps, hz, drives, interp, interp_len, hb_ms);
        const BusLoad l = bus_load(c);
        const BusLoad s = bus_load_streaming(c);
        const bool fits = l.load <= ceiling;
        if (markdown)
          std::printf("| %s | %s | %u | %.2f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %s |\n", b.name, v.name, hz,
                      l.frames, l.bits_nominal, l.bits_data, 1e6 * l.busy_s, 1e6 * l.cycle_s, 100.0 * l.load,
                      100.0 * s.load, fits ? "yes" : "no");
        else
          std::printf("%-17s %-17s %6u %8.2f %9.1f %9.1f %9.1f %9.1f %8.1f %9.1f  %s\n", b.name, v.name, hz, l.frames,
                      l.bits_nominal, l.bits_data, 1e6 * l.busy_s, 1e6 * l.cycle_s, 100.0 * l.load, 100.0 * s.load,
                      fits ? "yes" : "no");
      }
    }
  std::printf("\n%u drives; SYNC + enabled PDOs; heartbeats every %u ms (master and drives); "
              "%u interpolator frame(s) of %u bytes per cycle; worst-case bit stuffing. load = the worst case "
              "(event-driven PDOs at their highest rate: csp_velocity8's controlword every other cycle), "
              "streaming = a steady stream of setpoints (no controlword frames).\n",
              drives, hb_ms, interp, interp_len);
  return 0;
}
