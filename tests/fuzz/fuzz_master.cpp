// Fuzz target: the CANopen master's frame handling (canopen/master.hpp) — boot state
// machine, SDO client responses, heartbeat and EMCY consumers, TPDO decoding and the
// CiA 402 driver — against four simulated drives (sim/drives/sim_drive.hpp) with the
// fuzzer standing between them on the bus.
//
// Every step, the master polls and its frames go to the drives; the drives' answers go
// back to the master. The input chooses, per operation: let time pass (1-4 ms steps),
// inject an arbitrary frame into the master, inject a frame on a drive's COB-ID with
// fuzzed data, drop or corrupt the next drive answers, call enable / disable / quick
// stop / fault reset / NMT, and give setpoints (any double, NaN and infinities too).
// The first byte chooses a fresh start (the boot is fuzzed) or a copy of a master and
// drives that have already booted (LLVMFuzzerInitialize), so the operational paths are
// reached in every run.
//
// Properties, for any input:
//  - every frame the master sends is sendable (fuzz_input.hpp); one poll never
//    overflows the frame sink;
//  - after quick_stop_all() or disable(i), until the next enable, no RPDO of that
//    drive carries the enable-operation command (controlword 0x0F);
//  - feedback values in SI are finite.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/canopen/master.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/drives/sim_drive.hpp"
#include "fuzz_input.hpp"
#include "sim_link.hpp"

namespace {

using namespace delta::canopen;
namespace sd = delta::sim::drives;

constexpr std::size_t kDrives = 4;
constexpr std::uint64_t kMs = 1'000'000;

MasterConfig master_config() {
  MasterConfig c;
  c.cycle_period_ns = 4 * kMs;
  c.heartbeat_period_ms = 50;
  c.sdo_timeout_ns = 20 * kMs;
  c.boot_timeout_ns = 200 * kMs;
  c.enable_timeout_ns = 100 * kMs;
  c.bus = {1'000'000, 0};
  c.drive_count = kDrives;
  for (std::size_t i = 0; i < kDrives; ++i) {
    DriveConfig& d = c.drives[i];
    d = default_drive_config(static_cast<std::uint8_t>(i + 1), i == 3 ? cia402::kModeCst : cia402::kModeCsp);
    d.scaling.gear_ratio = 10.0;
    d.scaling.counts_per_rev = 131072.0;
    d.scaling.torque_limit_Nm = 30.0;
    d.producer_heartbeat_ms = 20;
    d.heartbeat_timeout_ns = 50 * static_cast<std::int64_t>(kMs);
  }
  return c;
}

struct World {
  Master master;
  std::array<sd::SimDrive, kDrives> drives{
      sd::SimDrive(params(1)), sd::SimDrive(params(2)), sd::SimDrive(params(3)), sd::SimDrive(params(4))};
  std::array<sd::InertiaAxis, kDrives> axes{};
  sd::InertiaPlant plant{axes.data(), kDrives};
  std::uint64_t now = 10 * kMs;

  static sd::DriveParams params(std::uint8_t node) {
    sd::DriveParams p;
    p.node_id = node;
    p.internal_rate_hz = 1000.0;  // one substep per 1 ms step: cheap
    return p;
  }

  void start() {
    FUZZ_CHECK(master.configure(master_config()));
    delta::fuzz::Collector out;
    for (std::size_t i = 0; i < kDrives; ++i) {
      drives[i].sense(plant.joint(i));
      drives[i].start(static_cast<std::int64_t>(now), out);
    }
    for (std::size_t k = 0; k < out.size(); ++k) master.on_frame(out[k], now);
  }
};

// The drives' answers in flight to the master; what the fuzzer does to them.
struct Meddle {
  unsigned drop = 0;     ///< drop this many of the next answers
  unsigned corrupt = 0;  ///< flip a byte in this many of the next answers
  std::uint8_t mask = 0;
  std::uint8_t pos = 0;
};

std::array<bool, kDrives> g_stopped{};  // quick stop / disable requested, no enable since

void check_master_frames(const FrameSink& sink) {
  FUZZ_CHECK(sink.dropped() == 0);
  for (const CanFrame& f : sink) {
    FUZZ_CHECK(delta::fuzz::sendable(f));
    for (std::size_t i = 0; i < kDrives; ++i) {
      if (f.id == kRpdoBase[0] + i + 1 && g_stopped[i] && f.len >= 2) {
        const std::uint16_t cw = get_u16(f.data.data());
        FUZZ_CHECK((cw & 0x008F) != cia402::kCwEnableOperation);
      }
    }
  }
}

// One step of dt: master poll -> drives -> plant -> drives' answers -> master.
void step(World& w, std::uint64_t dt, Meddle& md) {
  w.now += dt;
  FrameSink sink;
  (void)w.master.poll(w.now, sink);
  check_master_frames(sink);
  delta::fuzz::Collector out;
  const auto t = static_cast<std::int64_t>(w.now);
  for (const CanFrame& f : sink)
    for (auto& d : w.drives) (void)d.handle(f, t, out);
  const double sub = 1e-3;
  const int n = static_cast<int>(static_cast<double>(dt) * 1e-9 / sub + 0.5);
  for (int s = 0; s < n; ++s) {
    std::array<double, kDrives> tau{};
    for (std::size_t i = 0; i < kDrives; ++i) tau[i] = w.drives[i].substep(sub, out);
    w.plant.step(sub, tau.data());
    for (std::size_t i = 0; i < kDrives; ++i) w.drives[i].sense(w.plant.joint(i));
  }
  for (auto& d : w.drives) d.tick(t, out);
  for (std::size_t k = 0; k < out.size(); ++k) {
    CanFrame f = out[k];
    if (md.drop > 0) {
      --md.drop;
      continue;
    }
    if (md.corrupt > 0 && f.len > 0) {
      --md.corrupt;
      f.data[md.pos % f.len] ^= md.mask ? md.mask : 0x01;
    }
    w.master.on_frame(f, w.now);
  }
  for (std::size_t i = 0; i < kDrives; ++i) {
    const JointFeedback fb = w.master.feedback(i);
    FUZZ_CHECK(std::isfinite(fb.q_rad) && std::isfinite(fb.qd_rad_s) && std::isfinite(fb.tau_Nm));
  }
}

double fuzz_double(delta::fuzz::Input& in) {
  const std::uint8_t sel = in.u8();
  switch (sel % 8) {
    case 0: return std::nan("");
    case 1: return (sel & 0x80) ? -INFINITY : INFINITY;
    case 2: {
      const std::uint64_t bits = static_cast<std::uint64_t>(in.u32()) | (static_cast<std::uint64_t>(in.u32()) << 32);
      double d;
      std::memcpy(&d, &bits, sizeof d);
      return d;
    }
    default: return static_cast<double>(static_cast<std::int16_t>(in.u16())) * 1e-3;
  }
}

std::unique_ptr<World> g_booted;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_booted = std::make_unique<World>();
  g_booted->start();
  Meddle none;
  g_stopped = {};
  for (int k = 0; k < 2000 && !g_booted->master.all_operational(); ++k) step(*g_booted, kMs, none);
  FUZZ_CHECK(g_booted->master.all_operational());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  delta::fuzz::Input in(data, size);
  auto w = std::make_unique<World>();
  if (in.u8() & 1) {
    *w = *g_booted;
  } else {
    w->start();
  }
  g_stopped = {};
  Meddle md;
  int steps = 0;
  for (int k = 0; k < 400 && !in.empty() && steps < 1500; ++k) {
    switch (in.u8() % 9) {
      case 0:
        step(*w, kMs * (1 + in.u8() % 4), md);
        ++steps;
        break;
      case 1: {  // many steps
        const int n = 1 + in.u8() % 64;
        for (int s = 0; s < n; ++s) step(*w, kMs, md);
        steps += n;
        break;
      }
      case 2: w->master.on_frame(in.frame(), w->now); break;
      case 3: {  // a frame on a drive's COB-ID
        constexpr std::uint32_t bases[] = {0x080, 0x180, 0x280, 0x380, 0x480, 0x580, 0x700, 0x000};
        CanFrame f = in.frame();
        const std::uint8_t sel = in.u8();
        f.id = bases[sel % 8] + (sel % 8 == 7 ? 0x80 : 1 + (sel >> 3) % kDrives);
        f.flags &= CanFrame::kFd;
        w->master.on_frame(f, w->now);
        break;
      }
      case 4:
        md.drop = in.u8() % 8;
        break;
      case 5:
        md.corrupt = in.u8() % 8;
        md.mask = in.u8();
        md.pos = in.u8();
        break;
      case 6: {  // CiA 402 and NMT commands
        const std::uint8_t sel = in.u8();
        const std::size_t i = (sel >> 4) % kDrives;
        switch (sel % 8) {
          case 0: (void)w->master.enable_all(w->now); g_stopped = {}; break;
          case 1: (void)w->master.enable(i, w->now); g_stopped[i] = false; break;
          case 2: w->master.quick_stop_all(); g_stopped.fill(true); break;
          case 3: w->master.quick_stop(i); g_stopped[i] = true; break;
          case 4: w->master.disable(i); g_stopped[i] = true; break;
          case 5: w->master.fault_reset(i, w->now); break;
          default: {
            constexpr NmtCommand cmds[] = {NmtCommand::Start, NmtCommand::Stop, NmtCommand::PreOperational,
                                           NmtCommand::ResetNode, NmtCommand::ResetCommunication};
            w->master.nmt(cmds[in.u8() % 5], static_cast<std::uint8_t>(in.u8() % (kDrives + 1)));
            break;
          }
        }
        break;
      }
      default: {  // setpoint
        const std::size_t i = in.u8() % kDrives;
        JointSetpoint sp;
        sp.q_rad = fuzz_double(in);
        sp.qd_rad_s = fuzz_double(in);
        sp.tau_Nm = fuzz_double(in);
        (void)w->master.set_setpoint(i, sp);
        break;
      }
    }
  }
  return 0;
}
