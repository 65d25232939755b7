// deltactd: the controller node daemon. Wiring only: configuration, real-time set-up,
// the SocketCAN transport, the node's cycle in the periodic (SYNC producer) or
// SYNC-driven (consumer) loop, logging, telemetry, the status socket, systemd
// notification and the signals. See include/delta/node/node.hpp for the cycle.
#include <CLI/CLI.hpp>
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "delta/io/socketcan.hpp"
#include "delta/node/config.hpp"
#include "delta/node/node.hpp"
#include "delta/node/status.hpp"
#include "delta/rt/clock.hpp"
#include "delta/rt/log.hpp"
#include "delta/rt/loop.hpp"
#include "delta/rt/notify.hpp"
#include "delta/rt/reporter.hpp"
#include "delta/rt/setup.hpp"
#include "delta/rt/stats.hpp"
#include "delta/rt/time.hpp"

using namespace delta;

namespace {

spdlog::level::level_enum to_spdlog(node::LogLevelName l) {
  switch (l) {
    case node::LogLevelName::Trace: return spdlog::level::trace;
    case node::LogLevelName::Debug: return spdlog::level::debug;
    case node::LogLevelName::Info: return spdlog::level::info;
    case node::LogLevelName::Warn: return spdlog::level::warn;
    case node::LogLevelName::Error: return spdlog::level::err;
    case node::LogLevelName::Critical: return spdlog::level::critical;
  }
  return spdlog::level::info;
}

std::string status_line(const node::NodeStatus& s) {
  char b[160];
  std::snprintf(b, sizeof b, "%s, %llu cycles, bus load %.1f %%", control::state_name(s.state),
                static_cast<unsigned long long>(s.cycles), 100.0 * s.bus_load.load);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"deltactd: real-time computed-torque controller for delta robots over CANopen"};
  std::string config_path, iface, telemetry_path;
  double duration = 0.0;
  bool consumer = false;
  app.add_option("--config", config_path, "YAML configuration (config/delta.yaml documents every key)")->required();
  app.add_option("--iface", iface, "CAN interface, overrides bus.interface");
  app.add_option("--telemetry", telemetry_path, "per-cycle CSV, overrides telemetry.path");
  app.add_option("--duration", duration, "stop (controlled) after this many seconds; 0 = run until SIGTERM")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--lockstep-sync-consumer", consumer,
               "SYNC consumer: run one cycle per received SYNC (e.g. from delta-replay)");
  CLI11_PARSE(app, argc, argv);

  // Signals go to a waiting thread, never to the real-time thread.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

  auto logger = rt::make_logger("deltactd");
  node::NodeConfig cfg;
  try {
    cfg = node::load_node_config(config_path);
    if (!iface.empty()) cfg.interface = iface;
    if (!telemetry_path.empty()) cfg.telemetry.path = telemetry_path;
    if (consumer) cfg.master.sync_producer = false;
  } catch (const config::ConfigError& e) {
    logger->error("{}", e.what());
    return 2;
  }
  logger->set_level(to_spdlog(cfg.log_level));
  logger->info("{}: {} drives, {} on {} ({}), period {} us, mode {}, pose input {}", cfg.file, cfg.master.drive_count,
               cfg.master.sync_producer ? "SYNC producer" : "SYNC consumer", cfg.interface,
               cfg.master.fd ? "CAN FD" : "classic CAN", cfg.master.cycle_period_ns / 1000,
               control::mode_name(cfg.control.mode), node::pose_input_name(cfg.pose.source));

  rt::RtReport rep;
  rt::validate(cfg.rt, rep);
  rt::apply_process_setup(cfg.rt, rep);
  for (const auto& w : rep.warnings) logger->warn("real time: {}", w);
  for (const auto& e : rep.errors) logger->error("real time: {}", e);
  if (!rep.ok()) return 1;

  io::SocketCanOptions opt;
  opt.interface = cfg.interface;
  opt.fd = cfg.master.fd;
  std::string err;
  auto bus = io::SocketCanTransport::open(opt, err);
  if (!bus) {
    logger->error("{}", err);
    return 1;
  }

  auto log_queue = std::make_unique<rt::LogQueue>();
  rt::LogDrain drain(*log_queue, logger);
  drain.start();

  std::unique_ptr<node::TelemetryRing> ring;
  std::unique_ptr<node::TelemetryWriter> writer;
  std::FILE* tel_file = nullptr;
  if (!cfg.telemetry.path.empty()) {
    tel_file = std::fopen(cfg.telemetry.path.c_str(), "w");
    if (tel_file == nullptr) {
      logger->error("{}: cannot write telemetry: {}", cfg.telemetry.path, std::strerror(errno));
      return 1;
    }
    ring = std::make_unique<node::TelemetryRing>(cfg.telemetry.capacity);
    writer = std::make_unique<node::TelemetryWriter>(*ring, tel_file);
    writer->start();
  }

  auto n = std::make_unique<node::Node>(cfg, *bus, log_queue.get(), ring.get());
  if (!n->configure(err)) {
    logger->error("{}", err);
    return 1;
  }
  logger->info("bus load {:.1f} % of the cycle ({:.1f} us) while streaming; worst case {:.1f} % ({:.1f} us) "
               "with the event-driven PDOs at their highest rate",
               100.0 * n->master().streaming_load().load, 1e6 * n->master().streaming_load().busy_s,
               100.0 * n->master().load().load, 1e6 * n->master().load().busy_s);

  auto stats = std::make_unique<rt::CycleStats>();
  std::unique_ptr<node::StatusServer> status;
  if (!cfg.status.socket.empty()) {
    status = std::make_unique<node::StatusServer>(cfg.status.socket, *n, stats.get());
    if (!status->start(err)) {
      logger->error("{}", err);
      return 1;
    }
    logger->info("status socket {}", cfg.status.socket);
  }

  std::atomic<bool> stop_requested{false};
  std::thread sig_thread([&] {
    rt::make_thread_non_realtime();
    int s = 0;
    sigwait(&sigs, &s);
    stop_requested = true;
  });

  // The real-time thread.
  rt::LoopHealth health;
  std::atomic<bool> running{true};
  rt::RtReport thread_rep;
  std::atomic<bool> thread_ready{false};
  std::thread rt_thread([&] {
    rt::apply_thread_setup(cfg.rt, thread_rep);
    thread_ready = true;
    const std::int64_t period = cfg.master.cycle_period_ns;
    if (cfg.master.sync_producer) {
      rt::PeriodicClock clock(period);
      rt::OverrunReporter reporter(*log_queue);
      rt::LoopOptions lo;
      lo.reporter = &reporter;
      lo.health = &health;
      rt::run_periodic(clock, *stats, running, lo, [&](const rt::CycleTiming& t) {
        n->cycle(static_cast<std::uint64_t>(t.planned_ns), t.latency_ns);
      });
    } else {
      // SYNC-driven: wake on received frames; a cycle runs when one of them is a SYNC.
      rt::EventClock clock(period);
      while (running.load(std::memory_order_relaxed)) {
        bus->wait_readable(period);
        const std::int64_t now = rt::now_ns();
        const rt::CycleTiming t = clock.begin(now);
        const node::CycleReport r = n->cycle(static_cast<std::uint64_t>(now), 0);
        const std::int64_t compute = clock.end_compute();
        if (r.control_cycle) stats->record(t.latency_ns, compute, t.missed, 0);
        health.beat();
      }
    }
  });
  while (!thread_ready) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  for (const auto& w : thread_rep.warnings) logger->warn("real time: {}", w);
  logger->info("real time: {}", thread_rep.describe());

  // Supervision on the main thread: start, READY=1, STATUS=, watchdog, stop.
  rt::make_thread_non_realtime();
  rt::Notifier notifier;
  rt::Watchdog watchdog(health);
  n->request(node::kRequestStart);
  const std::int64_t t_start = rt::now_ns();
  bool ready = false, stopping = false;
  std::int64_t stop_deadline = 0;
  control::SupervisorState last = control::SupervisorState::Idle;
  auto snap = std::make_unique<node::NodeStatus>();
  std::array<std::uint32_t, node::kDriveCount> seen_errors{}, seen_emcy{};
  int rc = 0;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::int64_t now = rt::now_ns();
    watchdog.poll(now);
    n->read_status(*snap);
    if (snap->state != last) {
      last = snap->state;
      notifier.status(status_line(*snap));
      if (last == control::SupervisorState::Fault)
        logger->error("fault: drives quick-stopped or disabled; staying up (deltactl reset to clear)");
    }
    // The cycle logs numbers only; here, off the real-time thread, each new drive error
    // and EMCY once more in words (object, abort code and its text; EMCY code and text).
    for (std::size_t i = 0; i < snap->drives.size(); ++i) {
      const auto& d = snap->drives[i];
      char b[256];
      if (d.error_count != seen_errors[i]) {
        seen_errors[i] = d.error_count;
        if (d.error.kind != canopen::DriveErrorKind::None) {
          canopen::format_drive_error(d.node, d.error, b, sizeof b);
          logger->error("{}", b);
        }
      }
      if (d.emcy_count != seen_emcy[i]) {
        seen_emcy[i] = d.emcy_count;
        if (d.has_emcy) {
          canopen::format_emcy(d.last_emcy, b, sizeof b);
          if (d.last_emcy.error_code != 0) logger->error("{}", b);
          else logger->info("{}", b);
        }
      }
    }
    if (!ready && snap->state == control::SupervisorState::Running && snap->all_enabled) {
      ready = true;
      notifier.ready_with_status(status_line(*snap));
      logger->info("all drives in operation enabled: ready");
    }
    const bool timeout = duration > 0.0 && static_cast<double>(now - t_start) * 1e-9 >= duration;
    if (!stopping && (stop_requested.load() || timeout)) {
      stopping = true;
      notifier.stopping();
      logger->info("stopping: controlled stop, then disable");
      n->request(node::kRequestShutdown);
      stop_deadline = now + 5'000'000'000LL;
    }
    if (stopping) {
      const bool idle = snap->state == control::SupervisorState::Idle || snap->state == control::SupervisorState::Fault;
      if (idle || now > stop_deadline) {
        if (!idle) {
          logger->error("controlled stop did not finish in 5 s: quick stop");
          rc = 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the disable controlwords go out
        break;
      }
    }
  }
  running = false;
  rt_thread.join();
  // Wakes the signal thread's sigwait (SIGTERM is blocked everywhere else): a hand-off to a
  // thread that waits for exactly this signal, not a way to end a thread.
  if (!stop_requested.load()) pthread_kill(sig_thread.native_handle(), SIGTERM);  // NOLINT(bugprone-bad-signal-to-kill-thread)
  sig_thread.join();
  if (status) status->stop();
  if (writer) writer->stop();
  if (tel_file) std::fclose(tel_file);
  rt::StatsSnapshot* final_stats = new rt::StatsSnapshot();
  stats->snapshot(*final_stats);
  logger->info("{} cycles, {} overruns, latency p99 {:.1f} us max {:.1f} us, compute p99 {:.1f} us",
               final_stats->cycles, final_stats->overruns, 1e-3 * static_cast<double>(final_stats->latency.quantile(0.99)),
               1e-3 * static_cast<double>(final_stats->latency.max()),
               1e-3 * static_cast<double>(final_stats->compute.quantile(0.99)));
  delete final_stats;
  drain.stop();
  return rc;
}
