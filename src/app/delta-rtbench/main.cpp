// delta-rtbench: runs the real-time loop (PeriodicClock + CycleStats) at each requested
// rate for a given duration with a per-cycle workload, then prints wake-up latency and
// compute time percentiles; optionally runs cyclictest (rt-tests) with the same
// priority, CPU and interval right after each run, and prints both side by side.
//
//   delta-rtbench --rate 1000 --rate 4000 --duration 10 --priority 80 --cpu 1 --cyclictest
//
// Workloads: empty (nothing), spin:US (busy-wait US microseconds), model (the delta
// robot's IK, joint velocities/accelerations and inverse dynamics on the report's test
// trajectory, as the controller computes them per cycle).
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "delta/model/dynamics.hpp"
#include "delta/model/params.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/rt/alloc_guard.hpp"
#include "delta/rt/loop.hpp"
#include "delta/rt/setup.hpp"
#include "delta/rt/stats.hpp"
#include "delta/rt/time.hpp"

namespace {

using namespace delta;

struct Workload {
  enum Kind { Empty, Spin, Model } kind = Empty;
  std::int64_t spin_ns = 0;
  std::string text = "empty";
};

bool parse_workload(const std::string& s, Workload& w) {
  w.text = s;
  if (s == "empty") {
    w.kind = Workload::Empty;
    return true;
  }
  if (s == "model") {
    w.kind = Workload::Model;
    return true;
  }
  if (s.rfind("spin:", 0) == 0) {
    try {
      const double us = std::stod(s.substr(5));
      if (!(us >= 0)) return false;
      w.kind = Workload::Spin;
      w.spin_ns = static_cast<std::int64_t>(us * 1000.0);
      return true;
    } catch (...) {
      return false;
    }
  }
  return false;
}

struct NodeResult {
  std::unique_ptr<rt::StatsSnapshot> snap = std::make_unique<rt::StatsSnapshot>();
  rt::RtReport report;
  std::uint64_t allocations = 0;
  std::uint64_t model_failures = 0;
  double checksum = 0.0;
};

NodeResult run_node(double rate, double duration, const rt::RtConfig& cfg, const Workload& w) {
  NodeResult res;
  auto stats = std::make_unique<rt::CycleStats>();
  const auto period = static_cast<std::int64_t>(std::llround(1e9 / rate));
  const auto cycles = static_cast<std::uint64_t>(std::llround(duration * rate));
  const model::Params P = model::default_params();
  std::thread th([&] {
    rt::apply_thread_setup(cfg, res.report);
    if (!res.report.ok()) return;
    rt::PeriodicClock clock(period);
    std::atomic<bool> running{true};
    rt::LoopOptions opt;
    opt.max_cycles = cycles;
    model::KinData kd;
    model::Vec4 tau;
    double acc = 0.0;
    std::uint64_t failures = 0;
    {
      rt::NoAllocScope guard;
      rt::run_periodic(clock, *stats, running, opt, [&](const rt::CycleTiming& t) {
        switch (w.kind) {
          case Workload::Empty: break;
          case Workload::Spin: {
            const std::int64_t until = t.woke_ns + w.spin_ns;
            while (rt::now_ns() < until) {
            }
            break;
          }
          case Workload::Model: {
            const double time = std::fmod(static_cast<double>(t.cycle + 1) * static_cast<double>(period) * 1e-9,
                                          model::kTestTrajectoryDuration);
            const model::CartesianSample s = model::test_trajectory(time);
            model::Status st = model::inverse_kinematics(P, s.p, kd);
            if (st.ok()) st = model::differential_kinematics(P, s.pd, s.pdd, kd);
            if (st.ok()) {
              const model::MassModel m = model::mass_model(P, model::Reduction::Full, 0.5, s.p);
              st = model::inverse_dynamics(P, m, kd, s.phid, s.phidd, tau);
            }
            if (st.ok()) {
              acc += tau[0];
            } else {
              ++failures;
            }
            break;
          }
        }
      });
      res.allocations = guard.allocations() + guard.frees();
    }
    res.checksum = acc;
    res.model_failures = failures;
  });
  th.join();
  stats->snapshot(*res.snap);
  return res;
}

struct CyclictestResult {
  bool ok = false;
  std::string error;
  std::string command;
  std::vector<std::uint64_t> per_us;  // cyclictest's histogram: samples per whole us
  std::uint64_t count = 0;
  std::uint64_t overflows = 0;
  std::int64_t max_us = -1;

  // Percentiles from the 1 us histogram (same rank rule as rt::Histogram), in ns.
  rt::Summary summary() const {
    rt::Summary s;
    s.count = count;
    if (count == 0) return s;
    auto q = [&](double p) -> std::int64_t {
      const auto rank = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(count)));
      std::uint64_t seen = 0;
      for (std::size_t i = 0; i < per_us.size(); ++i) {
        seen += per_us[i];
        if (seen >= rank) return static_cast<std::int64_t>(i) * 1000;
      }
      return max_us * 1000;
    };
    s.p50 = q(0.5);
    s.p90 = q(0.9);
    s.p99 = q(0.99);
    s.p999 = q(0.999);
    s.max = max_us * 1000;
    return s;
  }
};

CyclictestResult run_cyclictest(const std::string& exe, double rate, double duration, int prio,
                                const std::vector<int>& cpus) {
  CyclictestResult r;
  const auto interval_us = static_cast<long>(std::llround(1e6 / rate));
  constexpr int kHistUs = 5000;
  std::string cmd = fmt::format("{} -q -m -t1 --policy=fifo -p {} -i {} -D {} -h {}", exe, prio, interval_us,
                                static_cast<long>(std::llround(duration)), kHistUs);
  if (!cpus.empty()) cmd += fmt::format(" -a {}", cpus.front());
  r.command = cmd;
  std::FILE* f = ::popen((cmd + " 2>&1").c_str(), "r");
  if (f == nullptr) {
    r.error = "cannot start cyclictest";
    return r;
  }
  char line[512];
  std::string other;
  bool any = false;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    long us = 0;
    unsigned long long n = 0;
    if (line[0] != '#' && std::sscanf(line, "%ld %llu", &us, &n) == 2) {
      if (us >= 0 && us < 1'000'000) {
        if (r.per_us.size() <= static_cast<std::size_t>(us)) r.per_us.resize(static_cast<std::size_t>(us) + 1, 0);
        r.per_us[static_cast<std::size_t>(us)] += n;
        r.count += n;
      }
      any = true;
    } else if (std::sscanf(line, "# Histogram Overflows: %llu", &n) == 1) {
      r.overflows = n;
    } else if (std::sscanf(line, "# Max Latencies: %ld", &us) == 1) {
      r.max_us = us;
    } else if (line[0] != '#') {
      other += line;
    }
  }
  const int rc = ::pclose(f);
  r.ok = any && rc == 0;
  if (!r.ok) r.error = fmt::format("cyclictest failed (status {}): {}", rc, other);
  return r;
}

std::string us(std::int64_t ns) { return fmt::format("{:.3f}", static_cast<double>(ns) * 1e-3); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Real-time loop benchmark: wake-up latency and compute time per cycle"};
  std::vector<double> rates;
  double duration = 10.0;
  int priority = 80;
  std::string cpu_text;
  std::string workload_text = "empty";
  bool cyclictest = false;
  std::string cyclictest_exe = "cyclictest";
  bool require_rt = false;
  app.add_option("--rate", rates, "cycle rate(s) [Hz] (default 1000 and 4000)")->check(CLI::Range(1.0, 100000.0));
  app.add_option("--duration", duration, "seconds per run")->check(CLI::Range(0.01, 86400.0));
  app.add_option("--priority", priority, "SCHED_FIFO priority (0: SCHED_OTHER)")->check(CLI::Range(0, 99));
  app.add_option("--cpu", cpu_text, "CPU list for the loop thread, e.g. 1 (cyclictest uses the first)");
  app.add_option("--workload", workload_text, "empty | spin:US | model");
  app.add_flag("--cyclictest", cyclictest, "run cyclictest after each run with the same settings");
  app.add_option("--cyclictest-path", cyclictest_exe, "cyclictest executable");
  app.add_flag("--require-rt", require_rt, "fail instead of warn if SCHED_FIFO or mlockall is refused");
  CLI11_PARSE(app, argc, argv);
  if (rates.empty()) rates = {1000.0, 4000.0};

  Workload w;
  if (!parse_workload(workload_text, w)) {
    fmt::print(stderr, "delta-rtbench: --workload '{}': expected empty, spin:US or model\n", workload_text);
    return 2;
  }
  rt::RtConfig cfg;
  cfg.priority = priority;
  cfg.require_fifo = require_rt;
  cfg.require_lock = require_rt;
  if (!cpu_text.empty()) {
    std::string err;
    if (!rt::parse_cpu_list(cpu_text, cfg.cpus, err)) {
      fmt::print(stderr, "delta-rtbench: --cpu: {}\n", err);
      return 2;
    }
  }
  rt::RtReport proc;
  rt::validate(cfg, proc);
  if (proc.ok()) rt::apply_process_setup(cfg, proc);
  if (!proc.ok()) {
    fmt::print(stderr, "delta-rtbench: real-time set-up failed:\n{}", proc.describe());
    return 1;
  }

  struct Row {
    std::string name;
    double rate;
    std::uint64_t cycles;
    std::uint64_t overruns;
    rt::Summary lat;
    rt::Summary comp;
    bool has_comp;
    std::string allocs;
  };
  std::vector<Row> rows;
  std::vector<std::string> notes;
  bool first = true;
  for (double rate : rates) {
    NodeResult n = run_node(rate, duration, cfg, w);
    if (!n.report.ok()) {
      fmt::print(stderr, "delta-rtbench: thread set-up failed:\n{}", n.report.describe());
      return 1;
    }
    if (first) {
      rt::RtReport all = n.report;  // thread part, plus the process part
      all.memory_locked = proc.memory_locked;
      all.malloc_tuned = proc.malloc_tuned;
      all.heap_prefaulted_kib = proc.heap_prefaulted_kib;
      all.warnings.insert(all.warnings.begin(), proc.warnings.begin(), proc.warnings.end());
      fmt::print("# real-time set-up\n{}", all.describe());
      first = false;
    }
    if (n.model_failures > 0) notes.push_back(fmt::format("{} Hz: {} model evaluations failed", rate, n.model_failures));
    rows.push_back({"delta-rt", rate, n.snap->cycles, n.snap->overruns, n.snap->latency.summary(),
                    n.snap->compute.summary(), true, fmt::format("{}", n.allocations)});
    if (n.snap->overruns > 0)
      notes.push_back(fmt::format("{} Hz: {} overruns, {} deadlines missed, worst {} us late", rate,
                                  n.snap->overruns, n.snap->missed, us(n.snap->worst_overrun_ns)));
    if (cyclictest) {
      CyclictestResult c = run_cyclictest(cyclictest_exe, rate, duration, priority, cfg.cpus);
      if (!c.ok) {
        notes.push_back(fmt::format("{} Hz: {}", rate, c.error));
        continue;
      }
      notes.push_back(fmt::format("{} Hz: {}", rate, c.command));
      if (c.overflows > 0) notes.push_back(fmt::format("{} Hz: cyclictest histogram overflows: {}", rate, c.overflows));
      rows.push_back({"cyclictest", rate, c.count + c.overflows, 0, c.summary(), {}, false, "-"});
    }
  }

  fmt::print("\n# workload: {}, {} s per run, priority {}, cpu {}\n", w.text, duration, priority,
             cpu_text.empty() ? std::string("any") : cpu_text);
  fmt::print("| loop | rate [Hz] | cycles | overruns | latency p50 | p90 | p99 | p99.9 | max [us] "
             "| compute p50 | p99 | p99.9 | max [us] | allocations |\n");
  fmt::print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    const std::string comp = r.has_comp ? fmt::format("{} | {} | {} | {}", us(r.comp.p50), us(r.comp.p99),
                                                      us(r.comp.p999), us(r.comp.max))
                                        : std::string("- | - | - | -");
    fmt::print("| {} | {:.0f} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", r.name, r.rate, r.cycles,
               r.name == "cyclictest" ? std::string("-") : std::to_string(r.overruns), us(r.lat.p50),
               us(r.lat.p90), us(r.lat.p99), us(r.lat.p999), us(r.lat.max), comp, r.allocs);
  }
  if (cyclictest) fmt::print("(cyclictest resolves 1 us: its percentiles are bucket floors)\n");
  for (const auto& n : notes) fmt::print("note: {}\n", n);
  return 0;
}
