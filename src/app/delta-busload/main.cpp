// delta-busload: bus load per control cycle for the default PDO layouts, from the same
// functions the master uses to refuse an overloaded configuration (canopen/master.hpp,
// canopen/busload.hpp). Worst-case bit stuffing throughout.
//
//   delta-busload                      the standard table (4 drives, classic 1 Mbit/s and
//                                      CAN FD 1/5 Mbit/s, CSP+offsets and CST, 250..2000 Hz)
//   delta-busload --drives 4 --interp 1 --interp-len 8 --ceiling 0.8 --markdown
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "delta/canopen/master.hpp"

using namespace delta::canopen;

namespace {

enum class Layout { Default, Packed12, Packed8 };

struct Variant {
  const char* name;
  std::int8_t mode;
  /// Default: the layout of pdo.hpp. Packed12 (FD only): one RPDO (controlword, target
  /// position, velocity and torque offsets) and one TPDO (statusword, position, velocity and
  /// torque actual), 12 bytes each. Packed8: one 8-byte RPDO (controlword, target position,
  /// torque offset) and one 8-byte TPDO (statusword, position and torque actual): no velocity
  /// offset and no velocity feedback.
  Layout layout;
};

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
    if (v.layout == Layout::Packed8) {
      PdoMapping rx = d.rpdo[0].map;
      rx.add(0x60B2, 0, 16);
      PdoMapping tx = d.tpdo[0].map;
      tx.add(0x6077, 0, 16);
      d.rpdo[0].map = rx;
      d.rpdo[1].enabled = false;
      d.tpdo[0].map = tx;
      d.tpdo[1].enabled = false;
    }
    if (v.layout == Layout::Packed12) {
      PdoMapping rx = d.rpdo[0].map;  // controlword + target
      if (v.mode != 10) {
        rx.add(0x60B1, 0, 32);
        rx.add(0x60B2, 0, 16);
      }
      PdoMapping tx = d.tpdo[0].map;  // statusword + position actual
      tx.add(0x606C, 0, 32);
      tx.add(0x6077, 0, 16);
      d.rpdo[0].map = rx;
      d.rpdo[1].enabled = false;
      d.tpdo[0].map = tx;
      d.tpdo[1].enabled = false;
    }
    c.drives[i] = d;
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"CAN bus load per control cycle (worst-case bit stuffing) for the default PDO layouts"};
  unsigned drives = 4, interp = 0, interp_len = 8, hb_ms = 100;
  double ceiling = 0.8;
  bool markdown = false;
  std::vector<unsigned> rates{250, 500, 1000, 2000};
  app.add_option("--drives", drives, "number of drives")->check(CLI::Range(1u, static_cast<unsigned>(kMaxDrives)));
  app.add_option("--interp", interp, "interpolator frames per cycle sharing the bus");
  app.add_option("--interp-len", interp_len, "interpolator frame length in bytes")->check(CLI::Range(0u, 64u));
  app.add_option("--heartbeat-ms", hb_ms, "heartbeat period of master and drives (0 = off)");
  app.add_option("--ceiling", ceiling, "refusal threshold as a fraction of the cycle");
  app.add_option("--rates", rates, "cycle rates in Hz");
  app.add_flag("--markdown", markdown, "print a Markdown table");
  CLI11_PARSE(app, argc, argv);

  struct Bus {
    const char* name;
    bool fd;
    std::uint32_t data_bps;
  };
  const Bus buses[] = {{"classic 1 Mbit/s", false, 0}, {"FD 1/5 Mbit/s", true, 5'000'000}};
  const Variant variants[] = {{"CSP+offsets", 8, Layout::Default},
                              {"CST", 10, Layout::Default},
                              {"CSP+torque off. 8 B", 8, Layout::Packed8},
                              {"CSP+offsets 12 B", 8, Layout::Packed12}};

  if (markdown) {
    std::printf("| bus | layout | rate [Hz] | frames/cycle | bits nominal | bits data | busy [us] | cycle [us] | load [%%] | fits %.0f %% |\n",
                100.0 * ceiling);
    std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---|\n");
  } else {
    std::printf("%-17s %-19s %6s %8s %9s %9s %9s %9s %8s  %s\n", "bus", "layout", "Hz", "frames", "bits-nom",
                "bits-data", "busy-us", "cycle-us", "load-%", "fits");
  }
  for (const Bus& b : buses)
    for (const Variant& v : variants) {
      if (v.layout == Layout::Packed12 && !b.fd) continue;  // 12-byte PDOs need FD
      for (unsigned hz : rates) {
        if (hz == 0) continue;
        const MasterConfig c = make_config(v, b.fd, b.data_bps, hz, drives, interp, interp_len, hb_ms);
        const BusLoad l = bus_load(c);
        const bool fits = l.load <= ceiling;
        if (markdown)
          std::printf("| %s | %s | %u | %.2f | %.1f | %.1f | %.1f | %.1f | %.1f | %s |\n", b.name, v.name, hz,
                      l.frames, l.bits_nominal, l.bits_data, 1e6 * l.busy_s, 1e6 * l.cycle_s, 100.0 * l.load,
                      fits ? "yes" : "no");
        else
          std::printf("%-17s %-19s %6u %8.2f %9.1f %9.1f %9.1f %9.1f %8.1f  %s\n", b.name, v.name, hz, l.frames,
                      l.bits_nominal, l.bits_data, 1e6 * l.busy_s, 1e6 * l.cycle_s, 100.0 * l.load,
                      fits ? "yes" : "no");
      }
    }
  std::printf("\n%u drives; SYNC + enabled RPDOs/TPDOs every cycle; heartbeats every %u ms (master and drives); "
              "%u interpolator frame(s) of %u bytes per cycle; worst-case bit stuffing.\n",
              drives, hb_ms, interp, interp_len);
  return 0;
}
