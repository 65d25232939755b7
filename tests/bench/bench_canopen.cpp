// CANopen encode/decode cost per control cycle (four drives, CSP with offsets):
//   BM_CanPdoCodecCycle  SI -> device units -> 8 RPDO frames; 8 TPDO frames -> device units -> SI
//   BM_CanMasterCycle    the master's cyclic path: 4 set_setpoint(), poll() emitting SYNC and
//                        8 RPDOs (CiA 402 driver included), 8 TPDOs through on_frame(), 4 feedback()
#include <benchmark/benchmark.h>

#include <array>
#include <memory>

#include "../canopen/fake_drive.hpp"
#include "delta/canopen/master.hpp"

using namespace delta::canopen;

namespace {

constexpr std::uint64_t kCycleNs = 4'000'000;

DriveScaling bench_scaling() {
  DriveScaling s;
  s.gear_ratio = 10.0;
  s.counts_per_rev = 131072.0;
  s.direction = -1;
  s.zero_offset_rad = 0.064;
  s.rated_torque_mNm = 1270.0;
  s.torque_limit_Nm = 30.0;
  return s;
}

void BM_CanPdoCodecCycle(benchmark::State& state) {
  const Scaler sc(bench_scaling());
  const PdoMapping r1 = default_rpdo1(8), r2 = default_rpdo2(), t1 = default_tpdo1(), t2 = default_tpdo2();
  std::array<CanFrame, 8> rx{}, tx{};
  ProcessValues fb;
  fb.statusword = 0x0637;
  fb.position_actual = 123456;
  fb.velocity_actual = -4321;
  fb.torque_actual = 250;
  for (int d = 0; d < 4; ++d) {
    encode_pdo(t1, fb, tx[2 * d]);
    encode_pdo(t2, fb, tx[2 * d + 1]);
  }
  double q = 0.1, acc = 0.0;
  for (auto _ : state) {
    for (int d = 0; d < 4; ++d) {
      ProcessValues pv;
      pv.controlword = 0x000F;
      pv.target_position = sc.position_to_counts(q + 0.01 * d).value;
      pv.velocity_offset = sc.velocity_to_device(0.5).value;
      pv.torque_offset = sc.torque_offset_to_permille(3.2).value;
      encode_pdo(r1, pv, rx[2 * d]);
      encode_pdo(r2, pv, rx[2 * d + 1]);
    }
    for (int d = 0; d < 4; ++d) {
      ProcessValues in;
      decode_pdo(t1, tx[2 * d], in);
      decode_pdo(t2, tx[2 * d + 1], in);
      acc += sc.counts_to_position(in.position_actual) + sc.device_to_velocity(in.velocity_actual) +
             sc.permille_to_torque(in.torque_actual);
    }
    q += 1e-6;
    benchmark::DoNotOptimize(rx);
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(state.iterations() * 16);  // frames per cycle
}
BENCHMARK(BM_CanPdoCodecCycle);

void BM_CanMasterCycle(benchmark::State& state) {
  MasterConfig c;
  c.cycle_period_ns = static_cast<std::int64_t>(kCycleNs);
  c.drive_count = 4;
  for (std::size_t i = 0; i < 4; ++i) {
    c.drives[i] = default_drive_config(static_cast<std::uint8_t>(i + 1), 8);
    c.drives[i].scaling = bench_scaling();
  }
  auto m = std::make_unique<Master>();
  if (!m->configure(c)) {
    state.SkipWithError(m->error_text());
    return;
  }
  // Boot against simulated devices (not timed).
  std::vector<test::FakeDrive> drives;
  for (std::uint8_t n = 1; n <= 4; ++n) drives.emplace_back(n);
  std::vector<CanFrame> to_master, to_drives;
  auto sink_to_master = [&](const CanFrame& f) { to_master.push_back(f); };
  auto out = std::make_unique<FrameSink>();
  std::uint64_t t = 0;
  auto exchange = [&] {
    out->clear();
    m->poll(t, *out);
    for (const CanFrame& f : *out)
      for (auto& d : drives) d.on_frame(f, sink_to_master);
    for (auto& d : drives) d.tick(t, sink_to_master);
    for (const CanFrame& f : to_master) m->on_frame(f, t);
    to_master.clear();
  };
  for (int k = 0; k < 5000 && !m->all_enabled(); ++k) {
    t += 1'000'000;
    if (m->all_operational() && !m->all_enabled()) m->enable_all(t);
    exchange();
  }
  if (!m->all_enabled()) {
    state.SkipWithError("drives did not reach operation enabled");
    return;
  }
  // The TPDOs of one cycle, as the drives sent them.
  std::vector<CanFrame> tpdos;
  t += kCycleNs;
  out->clear();
  m->poll(t, *out);
  for (const CanFrame& f : *out)
    for (auto& d : drives) d.on_frame(f, [&](const CanFrame& g) { tpdos.push_back(g); });
  double q = 0.1, acc = 0.0;
  for (auto _ : state) {
    t += kCycleNs;
    for (std::size_t i = 0; i < 4; ++i) m->set_setpoint(i, JointSetpoint{q + 0.01 * static_cast<double>(i), 0.5, 3.2});
    out->clear();
    m->poll(t, *out);
    for (const CanFrame& f : tpdos)
      if ((f.id & 0x780) == 0x180 || (f.id & 0x780) == 0x280) m->on_frame(f, t);
    for (std::size_t i = 0; i < 4; ++i) acc += m->feedback(i).q_rad;
    q += 1e-6;
    benchmark::DoNotOptimize(acc);
  }
  state.counters["frames_out"] = static_cast<double>(out->size());
}
BENCHMARK(BM_CanMasterCycle);

}  // namespace
