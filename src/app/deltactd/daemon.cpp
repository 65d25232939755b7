// deltactd's life: wiring of configuration, lock, real-time set-up, the bus, the node's
// cycle in the periodic (SYNC producer) or SYNC-driven (consumer) loop, logging,
// telemetry, the status socket, systemd notification and the signals; then the stop:
// controlled stop, disable, the drives left quiet, the exit status (lifecycle.hpp).
#include "daemon.hpp"

#include <CLI/CLI.hpp>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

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
#include "lifecycle.hpp"

namespace delta::daemon {
namespace {

using control::SupervisorState;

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

std::string status_line(const node::NodeStatus& s, bool waiting) {
  char b[200];
  std::snprintf(b, sizeof b, "%s%s, %llu cycles, bus load %.1f %%", control::state_name(s.state),
                waiting ? " (waiting for deltactl start)" : "", static_cast<unsigned long long>(s.cycles),
                100.0 * s.bus_load.load);
  return b;
}

const char* signal_name(int s) {
  switch (s) {
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    case SIGHUP: return "SIGHUP";
    default: return "signal";
  }
}

/// The telemetry output: a regular file (created if need be, emptied only once the
/// start-up has succeeded) or a FIFO (opened read-write so that the open never waits for
/// a reader and a reader going away is no error), written without blocking.
int open_telemetry(const std::string& path, bool& regular, std::string& error) {
  struct stat st {};
  const bool fifo = ::stat(path.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
  const int fd = fifo ? ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC)
                      : ::open(path.c_str(), O_WRONLY | O_CREAT | O_NONBLOCK | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = path + ": cannot write telemetry: " + std::strerror(errno);
    return -1;
  }
  regular = !fifo && ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
  return fd;
}

/// One line per drive: how it was left (canopen::QuietReport).
std::string quiet_line(const node::NodeConfig& cfg, const node::NodeStatus& s) {
  std::string o;
  for (std::size_t i = 0; i < node::kDriveCount; ++i) {
    const node::DriveSnapshot& d = s.drives[i];
    const canopen::QuietReport& q = d.quiet;
    if (!o.empty()) o += "; ";
    o += cfg.drive_names[i] + " (node " + std::to_string(d.node) + "): ";
    if (!q.heard) {
      o += "never heard, left alone";
      continue;
    }
    o += !q.enabled_here ? "not enabled by this run" : q.disabled ? "disabled" : "NOT seen disabled";
    o += q.consumer_off ? ", heartbeat consumer off" : ", heartbeat consumer NOT confirmed off";
    o += q.preoperational ? ", pre-operational" : ", NMT pre-operational not sent";
  }
  return o;
}

}  // namespace

int run_daemon(int argc, char** argv, const BusOpener& open_bus) {
  // A peer that hangs up (status client, telemetry reader) must never end the process:
  // writes report EPIPE instead (and the status socket sends with MSG_NOSIGNAL anyway).
  ::signal(SIGPIPE, SIG_IGN);
  // SIGTERM, SIGINT and SIGHUP go to a waiting thread, never to the real-time thread:
  // each is a controlled stop.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

  CLI::App app{"deltactd: real-time computed-torque controller for delta robots over CANopen"};
  std::string config_path, iface, telemetry_path;
  double duration = 0.0;
  bool consumer = false;
  app.add_option("--config", config_path, "YAML configuration (config/delta.yaml documents every key)")->required();
  app.add_option("--iface", iface, "CAN interface, overrides bus.interface");
  app.add_option("--telemetry", telemetry_path, "per-cycle CSV (a file or a FIFO), overrides telemetry.path");
  app.add_option("--duration", duration, "stop (controlled) after this many seconds; 0 = run until SIGTERM")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--lockstep-sync-consumer", consumer,
               "SYNC consumer: run one cycle per received SYNC (e.g. from delta-replay)");
  app.footer("Exit status: 0 clean stop, 1 start-up failed, 2 configuration error, 3 stopped in fault, "
             "4 boot failed (README \"Operating the daemon\").");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitClean : kExitConfig;
  }

  auto logger = rt::make_logger("deltactd");
  node::NodeConfig cfg;
  try {
    cfg = node::load_node_config(config_path);
    if (!iface.empty()) cfg.interface = iface;
    if (!telemetry_path.empty()) cfg.telemetry.path = telemetry_path;
    if (consumer) cfg.master.sync_producer = false;
  } catch (const config::ConfigError& e) {
    logger->error("{}", e.what());
    return kExitConfig;
  }
  logger->set_level(to_spdlog(cfg.log_level));
  logger->info("{}: {} drives, {} on {} ({}), period {} us, mode {}, pose input {}", cfg.file, cfg.master.drive_count,
               cfg.master.sync_producer ? "SYNC producer" : "SYNC consumer", cfg.interface,
               cfg.master.fd ? "CAN FD" : "classic CAN", cfg.master.cycle_period_ns / 1000,
               control::mode_name(cfg.control.mode), node::pose_input_name(cfg.pose.source));
  for (std::size_t i = 0; i < cfg.master.drive_count; ++i)
    if (cfg.eds[i])
      logger->info("{} (node {}): boot checked against {} ({} objects), identity expected 0x{:08X} / 0x{:08X}",
                   cfg.drive_names[i], cfg.master.drives[i].node_id, cfg.eds_path[i], cfg.eds[i]->objects.size(),
                   cfg.master.drives[i].expected.vendor, cfg.master.drives[i].expected.product);

  // One master per bus, before anything touches it.
  BusLock lock;
  std::string err;
  if (!lock.acquire(cfg.interface, err)) {
    logger->error("{}", err);
    return kExitStartup;
  }

  rt::RtReport rep;
  rt::validate(cfg.rt, rep);
  rt::apply_process_setup(cfg.rt, rep);
  for (const auto& w : rep.warnings) logger->warn("real time: {}", w);
  for (const auto& e : rep.errors) logger->error("real time: {}", e);
  if (!rep.ok()) return kExitStartup;

  std::unique_ptr<io::Transport> bus = open_bus(cfg, err);
  if (!bus) {
    logger->error("{}", err);
    return kExitStartup;
  }

  auto log_queue = std::make_unique<rt::LogQueue>();
  rt::LogDrain drain(*log_queue, logger);
  drain.start();

  int tel_fd = -1;
  bool tel_regular = false;
  std::unique_ptr<node::TelemetryRing> ring;
  if (!cfg.telemetry.path.empty()) {
    tel_fd = open_telemetry(cfg.telemetry.path, tel_regular, err);
    if (tel_fd < 0) {
      logger->error("{}", err);
      return kExitStartup;
    }
    ring = std::make_unique<node::TelemetryRing>(cfg.telemetry.capacity);
  }
  struct FdCloser {
    int& fd;
    ~FdCloser() {
      if (fd >= 0) ::close(fd);
    }
  } tel_closer{tel_fd};

  auto n = std::make_unique<node::Node>(cfg, *bus, log_queue.get(), ring.get());
  if (!n->configure(err)) {
    logger->error("{}", err);
    return kExitStartup;
  }
  logger->info("bus load {:.1f} % of the cycle ({:.1f} us) while streaming; worst case {:.1f} % ({:.1f} us) "
               "with the event-driven PDOs at their highest rate",
               100.0 * n->master().streaming_load().load, 1e6 * n->master().streaming_load().busy_s,
               100.0 * n->master().load().load, 1e6 * n->master().load().busy_s);

  auto stats = std::make_unique<rt::CycleStats>();
  std::unique_ptr<node::StatusServer> status;
  if (!cfg.status.socket.empty()) {
    node::StatusServerOptions so;
    so.log = [logger](bool warn, const std::string& line) {
      if (warn) logger->warn("status socket: {}", line);
      else logger->info("status socket: {}", line);
    };
    status = std::make_unique<node::StatusServer>(cfg.status.socket, *n, stats.get(), so);
    if (!status->start(err)) {
      logger->error("{}", err);
      return kExitStartup;
    }
    logger->info("status socket {}", cfg.status.socket);
  }

  // The start-up has succeeded: the telemetry file is emptied now (not before: a start
  // that fails leaves an old file as it was), and the run is recorded as under way.
  std::unique_ptr<node::TelemetryWriter> writer;
  if (tel_fd >= 0) {
    if (tel_regular && ::ftruncate(tel_fd, 0) != 0) logger->warn("{}: cannot empty: {}", cfg.telemetry.path, std::strerror(errno));
    writer = std::make_unique<node::TelemetryWriter>(*ring, tel_fd);
    writer->start();
  }
  const std::string state_path = state_file_path(cfg);
  const LastRunInfo last = read_last_run(state_path);
  const bool start_now = start_at_launch(cfg.start_on_launch, last.kind);
  if (!start_now && !status) {
    logger->error("the robot is to wait for deltactl start ({}), but there is no status socket to take it "
                  "(status.socket): not starting. Configure status.socket, or set control.start_on_launch: always",
                  cfg.start_on_launch == node::StartPolicy::Never ? "control.start_on_launch: never"
                                                                  : "the last run did not end cleanly");
    return kExitStartup;
  }
  if (state_path.empty())
    logger->info("no state file (status.state_file, $STATE_DIRECTORY): every launch counts as a first one");
  else
    logger->info("state file {}: {}", state_path, last.kind == LastRun::None ? "none yet" : "last run '" + last.line + "'");
  if (!state_path.empty() &&
      !write_run_state(state_path, "running pid " + std::to_string(::getpid()) + " " + cfg.file, err))
    logger->warn("state file: {} (the start policy cannot tell the next launch how this run ended)", err);

  std::atomic<int> stop_signal{0};
  std::thread sig_thread([&] {
    rt::make_thread_non_realtime();
    int s = 0;
    sigwait(&sigs, &s);
    stop_signal = s;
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

  // Supervision on the main thread: start, READY=1, STATUS=, watchdog, the stop.
  rt::make_thread_non_realtime();
  rt::Notifier notifier;
  rt::Watchdog watchdog(health);
  if (start_now) {
    logger->info("starting the robot at launch (control.start_on_launch: {}{}{})",
                 node::start_policy_name(cfg.start_on_launch), last.kind == LastRun::Clean ? "; last run: " : "",
                 last.kind == LastRun::Clean ? last.line : "");
    n->request(node::kRequestStart);
  } else if (cfg.start_on_launch == node::StartPolicy::Never) {
    logger->info("waiting for deltactl start (control.start_on_launch: never)");
  } else {
    logger->warn("waiting for deltactl start: the last run did not end cleanly ({}: '{}'; "
                 "control.start_on_launch: after_clean_exit)",
                 state_path, last.line);
  }
  const std::int64_t t_start = rt::now_ns();
  bool ready = false, stopping = false, quiescing = false;
  bool waiting = !start_now;  // for the operator's start
  RunEnd end;
  std::int64_t stop_deadline = 0, quiet_deadline = 0;
  SupervisorState last_state = SupervisorState::Idle;
  bool left_idle = false;
  bool enabled_said = false;  // "all drives in operation enabled" logged for this start
  auto snap = std::make_unique<node::NodeStatus>();
  std::array<std::uint32_t, node::kDriveCount> seen_errors{}, seen_emcy{};
  std::array<bool, node::kDriveCount> identified{};
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::int64_t now = rt::now_ns();
    lock.drain();
    watchdog.poll(now);
    n->read_status(*snap);
    if (snap->state != SupervisorState::Idle) {
      left_idle = true;
      waiting = false;
    }
    if (snap->state != last_state) {
      last_state = snap->state;
      notifier.status(status_line(*snap, waiting));
      if (last_state == SupervisorState::Fault && !snap->boot_failed)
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
      const bool configured = d.boot == canopen::BootStep::Configured || d.boot == canopen::BootStep::WaitOperational ||
                              d.boot == canopen::BootStep::Operational;
      if (!identified[i] && configured) {
        // What the boot read, once per drive (0x1008..0x100A are optional objects).
        identified[i] = true;
        auto str = [](const auto& a) { return a[0] != '\0' ? std::string("'") + a.data() + "'" : std::string("(none)"); };
        logger->info("node {} ({}): device type 0x{:08X} (profile {}), vendor 0x{:08X}, product 0x{:08X}, revision "
                     "0x{:08X}, serial 0x{:08X}; device name {}, hardware {}, software {}",
                     d.node, cfg.drive_names[i], d.device_type, d.device_type & 0xFFFF, d.identity.vendor,
                     d.identity.product, d.identity.revision, d.identity.serial, str(d.device_name),
                     str(d.hardware_version), str(d.software_version));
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
    // READY=1 once the launch is through: the drives enabled and running, or the daemon
    // waiting for the operator (not started, or back in idle, stopped or in fault after
    // its start): up and answering on its socket, STATUS= says which.
    const bool running_ok = snap->state == SupervisorState::Running && snap->all_enabled;
    if (running_ok && !enabled_said) logger->info("all drives in operation enabled: ready");  // once per start
    enabled_said = running_ok || (enabled_said && snap->state == SupervisorState::Running);
    if (!ready && !stopping) {
      const bool settled = (waiting && snap->state == SupervisorState::Idle) ||
                           (left_idle && (snap->state == SupervisorState::Idle || snap->state == SupervisorState::Stopped ||
                                          (snap->state == SupervisorState::Fault && !snap->boot_failed)));
      if (running_ok || settled) {
        ready = true;
        notifier.ready_with_status(status_line(*snap, waiting));
        if (!running_ok) logger->info("ready: {}", status_line(*snap, waiting));
      }
    }
    const bool timeout = duration > 0.0 && static_cast<double>(now - t_start) * 1e-9 >= duration;
    const int sig = stop_signal.load();
    if (!stopping && (sig != 0 || timeout || snap->boot_failed)) {
      stopping = true;
      end.boot_failed = snap->boot_failed;
      end.in_fault = snap->state == SupervisorState::Fault;
      notifier.stopping();
      n->begin_shutdown();
      const char* why = snap->boot_failed ? "boot failed" : sig != 0 ? signal_name(sig) : "--duration";
      switch (snap->state) {
        case SupervisorState::Running:
        case SupervisorState::Stopping:
        case SupervisorState::Stopped:
          logger->info("stopping ({}): controlled stop, then disable", why);
          break;
        case SupervisorState::Booting:
        case SupervisorState::Enabling:
          logger->info("stopping ({}) in {}: nothing moves; the drives are disabled", why,
                       control::state_name(snap->state));
          break;
        case SupervisorState::Fault:
          if (snap->boot_failed)
            logger->error("stopping: boot failed, no drive was started; leaving the drives quiet and exiting");
          else
            logger->warn("stopping ({}) in fault: the drives are quick-stopped or disabled already", why);
          break;
        case SupervisorState::Idle: logger->info("stopping ({}) while idle", why); break;
      }
      n->request(node::kRequestShutdown);
      stop_deadline = now + 5'000'000'000LL;
    }
    if (stopping && !quiescing) {
      const bool idle = snap->state == SupervisorState::Idle || snap->state == SupervisorState::Fault;
      if (idle || now > stop_deadline) {
        if (!idle) {
          logger->error("controlled stop did not finish in 5 s: the drives are disabled as they are");
          end.stop_timed_out = true;
        }
        end.in_fault = end.in_fault || snap->state == SupervisorState::Fault;
        quiescing = true;
        n->quiesce();
        quiet_deadline = now + 2'000'000'000LL;
      }
    }
    if (quiescing && (snap->quiet || now > quiet_deadline)) {
      if (snap->quiet) logger->info("drives left quiet: {}", quiet_line(cfg, *snap));
      else logger->error("drives not all left quiet within 2 s: {}", quiet_line(cfg, *snap));
      break;
    }
  }
  running = false;
  rt_thread.join();
  // Wakes the signal thread's sigwait (SIGTERM is blocked everywhere else): a hand-off to a
  // thread that waits for exactly this signal, not a way to end a thread.
  if (stop_signal.load() == 0) pthread_kill(sig_thread.native_handle(), SIGTERM);  // NOLINT(bugprone-bad-signal-to-kill-thread)
  sig_thread.join();
  if (status) status->stop();
  if (writer) {
    writer->stop(1000);  // a stalled reader gets one second, not the exit
    if (writer->error() != 0)
      logger->warn("telemetry: output failed ({}): {} records written, {} lost", std::strerror(writer->error()),
                   writer->written(), writer->lost());
    else if (writer->lost() != 0)
      logger->warn("telemetry: {} records written, {} not taken by the reader within 1 s at the exit (lost)",
                   writer->written(), writer->lost());
  }
  n->read_status(*snap);
  auto final_stats = std::make_unique<rt::StatsSnapshot>();
  stats->snapshot(*final_stats);
  logger->info("{} cycles, {} overruns, latency p99 {:.1f} us max {:.1f} us, compute p99 {:.1f} us",
               final_stats->cycles, final_stats->overruns, 1e-3 * static_cast<double>(final_stats->latency.quantile(0.99)),
               1e-3 * static_cast<double>(final_stats->latency.max()),
               1e-3 * static_cast<double>(final_stats->compute.quantile(0.99)));
  logger->info("counters: {} faults, {} guard interventions; dropped: {} telemetry records, {} log events, "
               "{} frames not sent (transmit queue full), {} frames not queued (cycle buffer full)",
               snap->faults, snap->guard_interventions, snap->telemetry_dropped, snap->events_dropped, snap->tx_dropped,
               snap->sink_dropped);
  const int rc = exit_status(end);
  if (rc == kExitClean) logger->info("exit status 0: {}", exit_status_text(rc));
  else logger->error("exit status {}: {}", rc, exit_status_text(rc));
  if (!state_path.empty() &&
      !write_run_state(state_path, rc == kExitClean ? "clean exit" : "exit " + std::to_string(rc) + " (" + exit_status_text(rc) + ")",
                       err))
    logger->warn("state file: {}", err);
  drain.stop();
  return rc;
}

}  // namespace delta::daemon
