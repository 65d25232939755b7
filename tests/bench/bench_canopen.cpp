// CANopen encode/decode cost per control cycle (four drives; the argument is the PDO
// preset: 0 csp_offsets, 2 csp_torque8, 3 csp_velocity8):
//   BM_CanPdoCodecCycle  SI -> device units -> the RPDO frames; the TPDO frames -> device
//                        units -> SI, with the per-call codecs encode_pdo / decode_pdo
//   BM_CanPdoPlanCycle   the same with the compiled plan (encode_planned / decode_planned)
//   BM_CanMasterCycle    the master's cyclic path: 4 set_setpoint(), poll() emitting SYNC and
//                        the RPDOs (CiA 402 driver included), the TPDOs through on_frame(),
//                        4 feedback()
#include <benchmark/benchmark.h>

#include <array>
#include <memory>
#include <vector>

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

/// One cycle of four drives' PDOs with preset `state.range(0)` (PdoPreset: 0 csp_offsets,
/// 2 csp_torque8, 3 csp_velocity8): SI -> device units -> the RPDO frames; the TPDO frames
/// -> device units -> SI. `plan`: the compiled plan (encode_planned / decode_planned, what
/// the master runs) or the per-call codecs of pdo.hpp (encode_pdo / decode_pdo, the path
/// before the plan), on the same frames.
void pdo_cycle(benchmark::State& state, bool plan) {
  const auto preset = static_cast<PdoPreset>(state.range(0));
  const PdoLayout l = pdo_preset_layout(preset, false, 2'000'000);
  PdoPlan pl;
  if (compile_pdo_plan(l, 1, pl) != PdoStatus::Ok) {
    state.SkipWithError("plan");
    return;
  }
  std::vector<PdoMapping> rmaps, tmaps;
  for (const auto& sl : l.rpdo)
    if (sl.enabled) rmaps.push_back(sl.map);
  for (const auto& sl : l.tpdo)
    if (sl.enabled) tmaps.push_back(sl.map);
  const Scaler sc(bench_scaling());
  std::array<CanFrame, 16> rx{}, tx{};
  ProcessValues fb;
  fb.statusword = 0x0637;
  fb.position_actual = 123456;
  fb.velocity_actual = -4321;
  fb.torque_actual = 250;
  const std::size_t nr = rmaps.size(), nt = tmaps.size();
  for (std::size_t d = 0; d < 4; ++d)
    for (std::size_t k = 0; k < nt; ++k) encode_pdo(tmaps[k], fb, tx[nt * d + k]);
  double q = 0.1, acc = 0.0;
  for (auto _ : state) {
    for (std::size_t d = 0; d < 4; ++d) {
      ProcessValues pv;
      pv.controlword = 0x000F;
      pv.target_position = sc.position_to_counts(q + 0.01 * static_cast<double>(d)).value;
      pv.velocity_offset = sc.velocity_to_device(0.5).value;
      pv.torque_offset = sc.torque_offset_to_permille(3.2).value;
      for (std::size_t k = 0; k < nr; ++k) {
        CanFrame& f = rx[nr * d + k];
        if (plan) {
          encode_planned(pl.rx[k], pv, f);
        } else {
          f.id = pdo_cob_id(PdoDir::Rx, static_cast<unsigned>(k + 1), 1);
          encode_pdo(rmaps[k], pv, f);
        }
      }
    }
    for (std::size_t d = 0; d < 4; ++d) {
      ProcessValues in;
      for (std::size_t k = 0; k < nt; ++k) {
        if (plan)
          decode_planned(pl.tx[k], tx[nt * d + k], in);
        else
          decode_pdo(tmaps[k], tx[nt * d + k], in);
      }
      acc += sc.counts_to_position(in.position_actual) + sc.device_to_velocity(in.velocity_actual) +
             sc.permille_to_torque(in.torque_actual);
    }
    q += 1e-6;
    benchmark::DoNotOptimize(rx);
    benchmark::DoNotOptimize(acc);
  }
  state.SetLabel(pdo_preset_name(preset));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(4 * (nr + nt)));  // frames per cycle
}

void BM_CanPdoCodecCycle(benchmark::State& state) { pdo_cycle(state, false); }
void BM_CanPdoPlanCycle(benchmark::State& state) { pdo_cycle(state, true); }
BENCHMARK(BM_CanPdoCodecCycle)->Arg(0)->Arg(2)->Arg(3);
BENCHMARK(BM_CanPdoPlanCycle)->Arg(0)->Arg(2)->Arg(3);

void BM_CanMasterCycle(benchmark::State& state) {
  const auto preset = static_cast<PdoPreset>(state.range(0));
  MasterConfig c;
  c.cycle_period_ns = static_cast<std::int64_t>(kCycleNs);
  c.drive_count = 4;
  for (std::size_t i = 0; i < 4; ++i) {
    c.drives[i] = default_drive_config(static_cast<std::uint8_t>(i + 1), 8);
    c.drives[i].scaling = bench_scaling();
    c.drives[i].set_pdo_layout(pdo_preset_layout(preset, false, c.cycle_period_ns));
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
  state.SetLabel(pdo_preset_name(preset));
  state.counters["frames_out"] = static_cast<double>(out->size());
}
BENCHMARK(BM_CanMasterCycle)->Arg(0)->Arg(2)->Arg(3);

}  // namespace
