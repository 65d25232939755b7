// What drives[].eds costs at start (load time, not the cycle): the simulated drive's data
// sheet (config/eds/delta-sim-drive.eds, about 1400 lines) read from memory, and one drive's
// boot (49 transfers with the default csp_offsets layout) checked against it.
//   BM_EdsRead   read_eds of the text
//   BM_EdsCheck  build_boot_plan + check_against_eds for one drive
#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>
#include <string>

#include "delta/canopen/boot.hpp"
#include "delta/canopen/eds.hpp"
#include "delta/canopen/eds_check.hpp"

using namespace delta::canopen;

namespace {

std::string sim_eds_text() {
  std::ifstream f(DELTA_SIM_EDS, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void BM_EdsRead(benchmark::State& state) {
  const std::string text = sim_eds_text();
  for (auto _ : state) {
    Dictionary d = read_eds(text, "delta-sim-drive.eds");
    benchmark::DoNotOptimize(d.objects.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(text.size()));
}
BENCHMARK(BM_EdsRead);

void BM_EdsCheck(benchmark::State& state) {
  const Dictionary d = read_eds(sim_eds_text(), "delta-sim-drive.eds");
  DriveConfig drive = default_drive_config(1, cia402::kModeCsp);
  drive.scaling.gear_ratio = 10.0;
  drive.max_torque_Nm = 60.0;
  for (auto _ : state) {
    BootPlan plan;
    build_boot_plan(drive, 0x7F, 4'000'000, plan);
    EdsCheck r = check_against_eds(d, drive, plan);
    benchmark::DoNotOptimize(r.ops.data());
  }
}
BENCHMARK(BM_EdsCheck);

}  // namespace
