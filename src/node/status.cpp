#include "delta/node/status.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <fcntl.h>
#include <grp.h>
#include <pwd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>

#include "delta/rt/setup.hpp"

namespace delta::node {
namespace {

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char b[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(b, sizeof b, f, ap);
  va_end(ap);
  return b;
}

const char* nmt_name(const DriveSnapshot& d) {
  if (!d.nmt_known) return "unknown";
  switch (d.nmt) {
    case canopen::NmtState::BootUp: return "boot-up";
    case canopen::NmtState::Stopped: return "stopped";
    case canopen::NmtState::Operational: return "operational";
    case canopen::NmtState::PreOperational: return "pre-operational";
  }
  return "?";
}

std::string drive_error(const DriveSnapshot& d) {
  char b[256];
  canopen::format_drive_error(d.node, d.error, b, sizeof b);
  return b;
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    o += c;
  }
  return o;
}

double us(double ns) { return 1e-3 * ns; }

}  // namespace

std::string format_status_text(const NodeConfig& cfg, const NodeStatus& s, const rt::StatsSnapshot* st) {
  std::string o;
  o += fmt("state: %s  mode: %s  payload: %.17g kg", control::state_name(s.state), control::mode_name(s.mode), s.payload);
  if (s.payload_target != s.payload) o += fmt(" (ramping to %.17g kg)", s.payload_target);
  if (cfg.control.payload_estimation.mode != control::PayloadEstimation::Off)
    o += fmt("  estimate: %.17g kg (%s)", s.payload_est, control::payload_estimation_name(cfg.control.payload_estimation.mode));
  o += fmt("  cycles: %llu\n", static_cast<unsigned long long>(s.cycles));
  o += fmt("bus: %s %s, period %.17g us, load %.1f %% (%.1f us per cycle), SYNC %llu (overruns %llu, missed %llu)\n",
           cfg.interface.c_str(), cfg.master.fd ? "CAN FD" : "classic", 1e-3 * static_cast<double>(cfg.master.cycle_period_ns),
           100.0 * s.bus_load.load, 1e6 * s.bus_load.busy_s, static_cast<unsigned long long>(s.sync_count),
           static_cast<unsigned long long>(s.sync_overruns), static_cast<unsigned long long>(s.syncs_missed));
  o += fmt("frames: tx %llu rx %llu tx-dropped %llu error-frames %llu bus-off %llu\n",
           static_cast<unsigned long long>(s.tx_frames), static_cast<unsigned long long>(s.rx_frames),
           static_cast<unsigned long long>(s.tx_dropped), static_cast<unsigned long long>(s.error_frames),
           static_cast<unsigned long long>(s.bus_off));
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    const DriveSnapshot& d = s.drives[i];
    o += fmt("drive %s (node %u): boot %s, NMT %s, CiA 402 %s (sw 0x%04X cw 0x%04X), q %.17g rad, tau %.17g N m%s\n",
             cfg.drive_names[i].c_str(), d.node, canopen::boot_step_name(d.boot), nmt_name(d),
             canopen::cia402::state_name(d.state), d.statusword, d.controlword, d.q, d.tau,
             d.heartbeat_lost ? ", HEARTBEAT LOST" : "");
    if (d.has_emcy)
      o += fmt("  last EMCY 0x%04X (register 0x%02X), %u in total\n", d.last_emcy.error_code,
               d.last_emcy.error_register, d.emcy_count);
    if (d.error_count) o += "  last error: " + drive_error(d) + "\n";
  }
  o += fmt("counters: faults %llu, guard interventions %llu; dropped: telemetry records %llu, log events %llu, "
           "frames not sent %llu (transmit queue full), frames not queued %llu (cycle buffer full)\n",
           static_cast<unsigned long long>(s.faults), static_cast<unsigned long long>(s.guard_interventions),
           static_cast<unsigned long long>(s.telemetry_dropped), static_cast<unsigned long long>(s.events_dropped),
           static_cast<unsigned long long>(s.tx_dropped), static_cast<unsigned long long>(s.sink_dropped));
  if (s.boot_failed) {
    if (s.boot_failed_drive >= 0)
      o += fmt("boot failed: drive %s (node %u); no drive was started\n",
               cfg.drive_names[static_cast<std::size_t>(s.boot_failed_drive)].c_str(),
               s.drives[static_cast<std::size_t>(s.boot_failed_drive)].node);
    else
      o += "boot failed: the drives were not all booted within the boot time-out; no drive was started\n";
  }
  o += fmt("poses: usable %llu, missing %llu, late %llu, jumps %llu, non-finite %llu\n",
           static_cast<unsigned long long>(s.pose.usable), static_cast<unsigned long long>(s.pose.missing),
           static_cast<unsigned long long>(s.pose.late), static_cast<unsigned long long>(s.pose.jumps),
           static_cast<unsigned long long>(s.pose.non_finite));
  if (st != nullptr && st->cycles > 0)
    o += fmt("loop: %llu cycles, overruns %llu, latency p50 %.1f p99 %.1f max %.1f us, compute p50 %.1f p99 %.1f max %.1f us\n",
             static_cast<unsigned long long>(st->cycles), static_cast<unsigned long long>(st->overruns),
             us(static_cast<double>(st->latency.quantile(0.5))), us(static_cast<double>(st->latency.quantile(0.99))),
             us(static_cast<double>(st->latency.max())), us(static_cast<double>(st->compute.quantile(0.5))),
             us(static_cast<double>(st->compute.quantile(0.99))), us(static_cast<double>(st->compute.max())));
  return o;
}

std::string format_status_json(const NodeConfig& cfg, const NodeStatus& s, const rt::StatsSnapshot* st) {
  std::string o = "{";
  o += fmt("\"state\":\"%s\",\"mode\":\"%s\",\"payload\":%.17g,\"payload_target\":%.17g,\"cycles\":%llu,",
           control::state_name(s.state), control::mode_name(s.mode), s.payload, s.payload_target,
           static_cast<unsigned long long>(s.cycles));
  // the belief and the online estimate by the telemetry's names (the estimate null when off)
  const bool est = cfg.control.payload_estimation.mode != control::PayloadEstimation::Off && std::isfinite(s.payload_est);
  o += fmt("\"payload_estimation\":\"%s\",\"payload_belief\":%.17g,\"payload_est\":%s,",
           control::payload_estimation_name(cfg.control.payload_estimation.mode), s.payload,
           est ? fmt("%.17g", s.payload_est).c_str() : "null");
  o += fmt("\"bus\":{\"interface\":\"%s\",\"fd\":%s,\"period_us\":%.17g,\"load\":%.17g,\"sync_count\":%llu,"
           "\"sync_overruns\":%llu,\"tx_frames\":%llu,\"rx_frames\":%llu,\"tx_dropped\":%llu},",
           json_escape(cfg.interface).c_str(), cfg.master.fd ? "true" : "false",
           1e-3 * static_cast<double>(cfg.master.cycle_period_ns), s.bus_load.load,
           static_cast<unsigned long long>(s.sync_count), static_cast<unsigned long long>(s.sync_overruns),
           static_cast<unsigned long long>(s.tx_frames), static_cast<unsigned long long>(s.rx_frames),
           static_cast<unsigned long long>(s.tx_dropped));
  o += "\"drives\":[";
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    const DriveSnapshot& d = s.drives[i];
    if (i) o += ",";
    o += fmt("{\"name\":\"%s\",\"node\":%u,\"boot\":\"%s\",\"nmt\":\"%s\",\"cia402\":\"%s\",\"statusword\":%u,"
             "\"heartbeat_lost\":%s,\"q\":%.17g,\"qd\":%.17g,\"tau\":%.17g,\"emcy_count\":%u",
             json_escape(cfg.drive_names[i]).c_str(), d.node, canopen::boot_step_name(d.boot), nmt_name(d),
             canopen::cia402::state_name(d.state), d.statusword, d.heartbeat_lost ? "true" : "false", d.q, d.qd,
             d.tau, d.emcy_count);
    if (d.has_emcy) o += fmt(",\"last_emcy\":%u", d.last_emcy.error_code);
    if (d.error_count) o += ",\"error\":\"" + json_escape(drive_error(d)) + "\"";
    o += "}";
  }
  o += "]";
  o += fmt(",\"faults\":%llu,\"guard_interventions\":%llu,\"boot_failed\":%s,\"dropped\":{\"telemetry\":%llu,"
           "\"events\":%llu,\"tx\":%llu,\"sink\":%llu}",
           static_cast<unsigned long long>(s.faults), static_cast<unsigned long long>(s.guard_interventions),
           s.boot_failed ? "true" : "false", static_cast<unsigned long long>(s.telemetry_dropped),
           static_cast<unsigned long long>(s.events_dropped), static_cast<unsigned long long>(s.tx_dropped),
           static_cast<unsigned long long>(s.sink_dropped));
  if (st != nullptr)
    o += fmt(",\"loop\":{\"cycles\":%llu,\"overruns\":%llu,\"latency_p99_us\":%.17g,\"latency_max_us\":%.17g,"
             "\"compute_p99_us\":%.17g,\"compute_max_us\":%.17g}",
             static_cast<unsigned long long>(st->cycles), static_cast<unsigned long long>(st->overruns),
             us(static_cast<double>(st->latency.quantile(0.99))), us(static_cast<double>(st->latency.max())),
             us(static_cast<double>(st->compute.quantile(0.99))), us(static_cast<double>(st->compute.max())));
  o += "}\n";
  return o;
}

// ---------------------------------------------------------------- who may command

bool may_command(const Peer& peer, const Peer& owner) noexcept {
  if (peer.uid == 0 || peer.uid == owner.uid || peer.gid == owner.gid) return true;
  return std::find(peer.groups.begin(), peer.groups.end(), owner.gid) != peer.groups.end();
}

std::vector<unsigned> user_groups(unsigned uid, unsigned gid) {
  long sz = ::sysconf(_SC_GETPW_R_SIZE_MAX);
  std::vector<char> buf(static_cast<std::size_t>(sz > 0 ? sz : 16384));
  passwd pw{};
  passwd* res = nullptr;
  while (::getpwuid_r(static_cast<uid_t>(uid), &pw, buf.data(), buf.size(), &res) == ERANGE && buf.size() < (1u << 20))
    buf.resize(buf.size() * 2);
  if (res == nullptr) return {};
  int n = 32;
  std::vector<gid_t> g(static_cast<std::size_t>(n));
  while (::getgrouplist(pw.pw_name, static_cast<gid_t>(gid), g.data(), &n) < 0) {
    if (n <= static_cast<int>(g.size())) n = static_cast<int>(g.size()) * 2;  // glibc sets n; be safe
    if (n > 65536) return {};
    g.resize(static_cast<std::size_t>(n));
  }
  return std::vector<unsigned>(g.begin(), g.begin() + n);
}

// ---------------------------------------------------------------- requests

namespace {

/// The request as an operator wrote it, for an error message: printable, at most 40 bytes.
std::string quoted(std::string_view s) {
  std::string o;
  for (char c : s.substr(0, 40)) o += static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7E ? '?' : c;
  if (s.size() > 40) o += "...";
  return o;
}

/// A decimal number and nothing else: no hexadecimal, no leading blank or sign '+', no
/// trailing bytes (a NUL included). nullopt otherwise.
std::optional<double> decimal(std::string_view s) {
  if (s.empty()) return std::nullopt;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || c == '.' || c == '-' || c == 'e' || c == 'E')) return std::nullopt;
  double v = 0.0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v, std::chars_format::general);
  if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::int64_t mono_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

StatusRequest parse_status_request(std::string_view line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
  StatusRequest r;
  if (line.empty() || line == "status") {
    r.kind = StatusRequest::Kind::Status;
  } else if (line == "status json") {
    r.kind = StatusRequest::Kind::StatusJson;
  } else if (line == "start" || line == "stop" || line == "reset") {
    r.kind = StatusRequest::Kind::Command;
    r.command = line == "start" ? OperatorCommand::Start : line == "stop" ? OperatorCommand::Stop : OperatorCommand::Reset;
  } else if (line == "payload" || line.rfind("payload ", 0) == 0) {
    // "payload" and one decimal number in kg: "payload12" is no command, "payload 0x10" no number.
    if (auto kg = line.size() > 8 ? decimal(line.substr(8)) : std::nullopt) {
      r.kind = StatusRequest::Kind::Payload;
      r.kg = *kg;
    } else {
      r.error = "error: payload needs one finite decimal number in kg (e.g. payload 1.5)\n";
    }
  } else {
    r.error = "error: unknown request '" + quoted(line) + "' (expected status, status json, start, stop, reset, payload KG)\n";
  }
  return r;
}

std::optional<std::string> immediate_reply(const StatusRequest& r, bool allowed, Node& node, const rt::CycleStats* stats) {
  switch (r.kind) {
    case StatusRequest::Kind::Status:
    case StatusRequest::Kind::StatusJson: {
      auto s = std::make_unique<NodeStatus>();
      node.read_status(*s);
      std::unique_ptr<rt::StatsSnapshot> snap;
      if (stats != nullptr) {
        snap = std::make_unique<rt::StatsSnapshot>();
        stats->snapshot(*snap);
      }
      return r.kind == StatusRequest::Kind::StatusJson ? format_status_json(node.config(), *s, snap.get())
                                                       : format_status_text(node.config(), *s, snap.get());
    }
    case StatusRequest::Kind::Invalid: return r.error;
    case StatusRequest::Kind::Command:
    case StatusRequest::Kind::Payload: break;
  }
  if (!allowed) return std::string("error: permission denied (commands need the daemon's user or group)\n");
  if (r.kind == StatusRequest::Kind::Command) return std::nullopt;
  const double before = node.controller().payload();
  if (!node.set_payload(r.kg))
    return fmt("error: payload %.17g kg refused (expected 0 to control.max_payload = %.17g kg)\n", r.kg,
               node.config().control.max_payload);
  const double rate = node.config().control.payload_rate;
  const char* st = control::state_name(node.state());
  if (rate <= 0.0 || before == r.kg) return fmt("ok payload: %.17g kg (state %s)\n", r.kg, st);
  return fmt("ok payload: belief ramps from %.17g to %.17g kg at %.17g kg/s, %.3g s (state %s)\n", before, r.kg, rate,
             std::abs(r.kg - before) / rate, st);
}

std::string format_command_reply(const CommandResult& r) {
  const char* st = control::state_name(r.state);
  if (control::outcome_ok(r.outcome))
    return fmt("ok %s: %s (state %s)\n", control::outcome_word(r.outcome), control::outcome_text(r.outcome), st);
  return fmt("refused: %s: %s (state %s)\n", operator_command_name(r.command), control::outcome_text(r.outcome), st);
}

std::string format_withdrawn_reply(OperatorCommand c, std::int64_t waited_ms) {
  return fmt("error: %s not taken by the control loop within %lld ms: withdrawn, nothing done\n",
             operator_command_name(c), static_cast<long long>(waited_ms));
}

std::string handle_status_request(const std::string& line, const Peer& peer, const Peer& owner, Node& node,
                                  const rt::CycleStats* stats, std::int64_t wait_ms) {
  const StatusRequest r = parse_status_request(line);
  if (auto reply = immediate_reply(r, may_command(peer, owner), node, stats)) return *reply;
  const std::int64_t t0 = mono_ms();
  std::uint32_t ticket = 0;
  CommandResult res;
  for (;;) {
    if (ticket == 0) ticket = node.post_command(r.command);
    if (ticket != 0 && node.command_result(ticket, res)) return format_command_reply(res);
    if (mono_ms() - t0 >= wait_ms) {
      if (ticket == 0 || node.withdraw_command(ticket)) return format_withdrawn_reply(r.command, wait_ms);
      // taken just now: its result is on the way
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

// ---------------------------------------------------------------- the server

StatusServer::StatusServer(std::string path, Node& node, const rt::CycleStats* stats, StatusServerOptions opt)
    : path_(std::move(path)), node_(node), stats_(stats), opt_(std::move(opt)) {}

StatusServer::~StatusServer() { stop(); }

bool StatusServer::start(std::string& error) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (path_.empty() || path_.size() >= sizeof a.sun_path) {
    error = path_ + ": socket path empty or too long";
    return false;
  }
  std::memcpy(a.sun_path, path_.c_str(), path_.size() + 1);
  // What is there already: nothing, a stale socket (removed), or something that is kept.
  struct stat st {};
  if (::lstat(path_.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      error = path_ + ": exists and is not a socket: refusing to replace it (status.socket names another file?)";
      return false;
    }
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (probe < 0) {
      error = std::string("status socket: ") + std::strerror(errno);
      return false;
    }
    const int rc = ::connect(probe, reinterpret_cast<sockaddr*>(&a), sizeof a);
    const int e = errno;
    ::close(probe);
    if (rc == 0 || e == EAGAIN || e == EINPROGRESS) {
      error = path_ + ": a running process serves this socket (another deltactd?): refusing to take it over";
      return false;
    }
    if (e != ECONNREFUSED) {
      error = path_ + ": exists and cannot be checked: " + std::strerror(e);
      return false;
    }
    if (::unlink(path_.c_str()) != 0 && errno != ENOENT) {  // a stale socket of a process that is gone
      error = path_ + ": stale socket cannot be removed: " + std::strerror(errno);
      return false;
    }
    if (opt_.log) opt_.log(false, "status socket " + path_ + ": removed a stale socket (nobody listening)");
  }
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) {
    error = std::string("status socket: ") + std::strerror(errno);
    return false;
  }
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    error = path_ + ": " + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  struct stat mine {};
  if (::chmod(path_.c_str(), 0660) != 0 || ::stat(path_.c_str(), &mine) != 0 || ::listen(fd_, 64) != 0) {
    error = path_ + ": " + std::strerror(errno);
    ::close(fd_);
    ::unlink(path_.c_str());
    fd_ = -1;
    return false;
  }
  dev_ = mine.st_dev;
  ino_ = mine.st_ino;
  run_ = true;
  thread_ = std::thread([this] { serve(); });
  return true;
}

void StatusServer::stop() {
  run_ = false;
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
    struct stat st {};
    // Only our own socket: not a file someone put there since.
    if (::lstat(path_.c_str(), &st) == 0 && st.st_dev == dev_ && st.st_ino == ino_) ::unlink(path_.c_str());
  }
}

namespace {

constexpr std::size_t kMaxRequest = 1024;

struct Conn {
  enum class Phase : std::uint8_t { Reading, Command, Writing };
  int fd = -1;
  Peer peer{};
  pid_t pid = 0;
  Phase phase = Phase::Reading;
  std::string in, out;
  std::size_t off = 0;
  std::int64_t deadline_ms = 0;  ///< reading: the request; writing: the reply taken
  OperatorCommand command = OperatorCommand::None;
  std::uint32_t ticket = 0;
  std::int64_t command_t0_ms = 0;
  bool withdraw_failed = false;
};

/// Sends what it can without blocking and without SIGPIPE; false when the peer is gone.
bool send_some(Conn& c) {
  while (c.off < c.out.size()) {
    const ssize_t n = ::send(c.fd, c.out.data() + c.off, c.out.size() - c.off, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.off += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    return n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
  }
  return true;
}

}  // namespace

void StatusServer::serve() {
  rt::make_thread_non_realtime();
  const Peer owner{static_cast<unsigned>(::geteuid()), static_cast<unsigned>(::getegid()), {}};
  std::vector<std::unique_ptr<Conn>> conns;
  std::deque<Conn*> queue;  // commands in arrival order; the front one is (being) posted
  std::vector<pollfd> pfd;
  auto who = [](const Conn& c) {
    return fmt("uid %u (pid %d)", c.peer.uid, static_cast<int>(c.pid));
  };
  auto reply = [&](Conn& c, std::string text) {
    c.out = std::move(text);
    c.off = 0;
    c.phase = Conn::Phase::Writing;
    c.deadline_ms = mono_ms() + opt_.reply_timeout_ms;
  };
  auto process = [&](Conn& c) {
    const std::size_t nl = c.in.find('\n');
    if (nl == std::string::npos && c.in.size() >= kMaxRequest) {
      reply(c, fmt("error: request longer than %zu bytes\n", kMaxRequest));
      return;
    }
    const StatusRequest r = parse_status_request(std::string_view(c.in).substr(0, nl));
    const bool allowed = may_command(c.peer, owner);
    std::optional<std::string> now = immediate_reply(r, allowed, node_, stats_);
    if (r.kind == StatusRequest::Kind::Payload && allowed && opt_.log && now)
      opt_.log(now->rfind("error:", 0) == 0, "payload " + fmt("%.17g", r.kg) + " from " + who(c) + ": " +
                                                 now->substr(0, now->size() - 1));
    if (now) {
      if (r.kind == StatusRequest::Kind::Command && opt_.log)
        opt_.log(true, std::string(operator_command_name(r.command)) + " from " + who(c) + ": permission denied");
      reply(c, std::move(*now));
      return;
    }
    c.phase = Conn::Phase::Command;
    c.command = r.command;
    c.command_t0_ms = mono_ms();
    queue.push_back(&c);
  };

  while (run_.load()) {
    const std::int64_t now = mono_ms();
    // 1. the command at the front of the queue: post, take the result, or withdraw.
    while (!queue.empty()) {
      Conn& c = *queue.front();
      if (c.ticket == 0) c.ticket = node_.post_command(c.command);
      CommandResult res;
      std::string text;
      if (c.ticket != 0 && node_.command_result(c.ticket, res)) {
        text = format_command_reply(res);
      } else if (now - c.command_t0_ms >= opt_.command_timeout_ms && !c.withdraw_failed) {
        if (c.ticket == 0 || node_.withdraw_command(c.ticket)) {
          text = format_withdrawn_reply(c.command, opt_.command_timeout_ms);
          timed_out_.fetch_add(1, std::memory_order_relaxed);
        } else {
          c.withdraw_failed = true;  // taken in this instant: the result follows
        }
      }
      if (text.empty()) break;
      if (opt_.log)
        opt_.log(text.rfind("ok ", 0) != 0,
                 std::string(operator_command_name(c.command)) + " from " + who(c) + ": " + text.substr(0, text.size() - 1));
      reply(c, std::move(text));
      queue.pop_front();
    }
    // 2. deadlines.
    for (auto& cp : conns) {
      Conn& c = *cp;
      if (c.fd < 0 || now < c.deadline_ms) continue;
      if (c.phase == Conn::Phase::Reading) {
        if (c.in.empty()) {
          reply(c, fmt("error: no request within %lld ms\n", static_cast<long long>(opt_.request_timeout_ms)));
        } else {
          process(c);  // a request without its newline
        }
        timed_out_.fetch_add(1, std::memory_order_relaxed);
      } else if (c.phase == Conn::Phase::Writing) {
        ::close(c.fd);  // the peer does not take its reply
        c.fd = -1;
        timed_out_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    // Writing connections first try at once (most replies fit the socket buffer).
    for (auto& cp : conns) {
      Conn& c = *cp;
      if (c.fd < 0 || c.phase != Conn::Phase::Writing) continue;
      if (!send_some(c) || c.off == c.out.size()) {
        ::close(c.fd);
        c.fd = -1;
      }
    }
    conns.erase(std::remove_if(conns.begin(), conns.end(),
                               [](const std::unique_ptr<Conn>& c) { return c->fd < 0; }),
                conns.end());
    // 3. poll.
    pfd.clear();
    pfd.push_back(pollfd{fd_, POLLIN, 0});
    std::int64_t wait = 100;
    for (auto& cp : conns) {
      const Conn& c = *cp;
      const short ev = c.phase == Conn::Phase::Reading ? POLLIN : c.phase == Conn::Phase::Writing ? POLLOUT : 0;
      pfd.push_back(pollfd{c.phase == Conn::Phase::Command ? -1 : c.fd, ev, 0});
      if (c.phase != Conn::Phase::Command) wait = std::min(wait, std::max<std::int64_t>(0, c.deadline_ms - now));
    }
    if (!queue.empty()) wait = std::min<std::int64_t>(wait, 1);  // the cycle's answer comes within a period
    if (::poll(pfd.data(), pfd.size(), static_cast<int>(wait)) < 0 && errno != EINTR) continue;
    // 4. connections' I/O (pfd[k + 1] belongs to conns[k], which has not changed since).
    const std::size_t n_before = conns.size();
    for (std::size_t k = 0; k < n_before; ++k) {
      Conn& c = *conns[k];
      const short re = pfd[k + 1].revents;
      if (re == 0 || c.fd < 0) continue;
      if (c.phase == Conn::Phase::Reading) {
        char buf[512];
        const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n > 0) {
          c.in.append(buf, static_cast<std::size_t>(n));
          if (c.in.find('\n') != std::string::npos || c.in.size() >= kMaxRequest) process(c);
        } else if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
          if (c.in.empty()) {  // connected and hung up: nothing to answer
            ::close(c.fd);
            c.fd = -1;
          } else {
            process(c);  // the request without its newline, then the end of the stream
          }
        }
      } else if (c.phase == Conn::Phase::Writing) {
        if (!send_some(c) || c.off == c.out.size()) {
          ::close(c.fd);
          c.fd = -1;
        }
      }
    }
    // 5. new connections.
    if (pfd[0].revents & POLLIN) {
      for (;;) {
        const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
        if (fd < 0) break;
        accepted_.fetch_add(1, std::memory_order_relaxed);
        if (conns.size() >= opt_.max_clients) {
          const std::string busy = fmt("error: busy (%zu connections open): try again\n", opt_.max_clients);
          (void)::send(fd, busy.data(), busy.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
          ::close(fd);
          busy_.fetch_add(1, std::memory_order_relaxed);
          continue;
        }
        auto c = std::make_unique<Conn>();
        c->fd = fd;
        c->peer = Peer{0xFFFFFFFFu, 0xFFFFFFFFu, {}};
        ucred cred{};
        socklen_t len = sizeof cred;
        if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0) {
          c->peer.uid = static_cast<unsigned>(cred.uid);
          c->peer.gid = static_cast<unsigned>(cred.gid);
          c->pid = cred.pid;
          if (c->peer.uid != 0 && c->peer.uid != owner.uid && c->peer.gid != owner.gid)
            c->peer.groups = user_groups(c->peer.uid, c->peer.gid);
        }
        c->deadline_ms = mono_ms() + opt_.request_timeout_ms;
        conns.push_back(std::move(c));
      }
    }
  }
  // Commands still queued at the stop: withdrawn if not taken (the daemon is going).
  for (Conn* c : queue)
    if (c->ticket != 0) (void)node_.withdraw_command(c->ticket);
  for (auto& c : conns)
    if (c->fd >= 0) ::close(c->fd);
}

}  // namespace delta::node
