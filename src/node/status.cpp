#include "delta/node/status.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdarg>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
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
  o += fmt("state: %s  mode: %s  payload: %.17g kg  cycles: %llu\n", control::state_name(s.state),
           control::mode_name(s.mode), s.payload, static_cast<unsigned long long>(s.cycles));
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
  o += fmt("\"state\":\"%s\",\"mode\":\"%s\",\"payload\":%.17g,\"cycles\":%llu,", control::state_name(s.state),
           control::mode_name(s.mode), s.payload, static_cast<unsigned long long>(s.cycles));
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
  if (st != nullptr)
    o += fmt(",\"loop\":{\"cycles\":%llu,\"overruns\":%llu,\"latency_p99_us\":%.17g,\"latency_max_us\":%.17g,"
             "\"compute_p99_us\":%.17g,\"compute_max_us\":%.17g}",
             static_cast<unsigned long long>(st->cycles), static_cast<unsigned long long>(st->overruns),
             us(static_cast<double>(st->latency.quantile(0.99))), us(static_cast<double>(st->latency.max())),
             us(static_cast<double>(st->compute.quantile(0.99))), us(static_cast<double>(st->compute.max())));
  o += "}\n";
  return o;
}

std::string handle_status_request(const std::string& line_in, const Peer& peer, const Peer& owner, Node& node,
                                  const rt::CycleStats* stats) {
  std::string line = line_in;
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) line.pop_back();
  auto status = [&](bool json) {
    auto s = std::make_unique<NodeStatus>();
    node.read_status(*s);
    std::unique_ptr<rt::StatsSnapshot> snap;
    if (stats != nullptr) {
      snap = std::make_unique<rt::StatsSnapshot>();
      stats->snapshot(*snap);
    }
    return json ? format_status_json(node.config(), *s, snap.get()) : format_status_text(node.config(), *s, snap.get());
  };
  if (line == "status" || line.empty()) return status(false);
  if (line == "status json") return status(true);
  const bool allowed = peer.uid == 0 || peer.uid == owner.uid || peer.gid == owner.gid;
  // "payload" alone or "payload " and the number: "payload12" is no command (it was read as 2 kg).
  const bool command =
      line == "start" || line == "stop" || line == "reset" || line == "payload" || line.rfind("payload ", 0) == 0;
  if (!command) return "error: unknown request '" + line + "' (expected status, status json, start, stop, reset, payload KG)\n";
  if (!allowed) return "error: permission denied (commands need the daemon's user or group)\n";
  if (line == "start") {
    node.request(kRequestStart);
    return "ok\n";
  }
  if (line == "stop") {
    node.request(kRequestStop);
    return "ok\n";
  }
  if (line == "reset") {
    node.request(kRequestReset);
    return "ok\n";
  }
  const std::string arg = line.size() > 8 ? line.substr(8) : "";
  char* end = nullptr;
  const double kg = std::strtod(arg.c_str(), &end);
  if (arg.empty() || end == nullptr || *end != '\0' || !std::isfinite(kg)) return "error: payload needs a number in kg\n";
  if (!node.set_payload(kg)) return "error: payload refused (expected 0 to max_payload kg)\n";
  return "ok\n";
}

StatusServer::StatusServer(std::string path, Node& node, const rt::CycleStats* stats)
    : path_(std::move(path)), node_(node), stats_(stats) {}

StatusServer::~StatusServer() { stop(); }

bool StatusServer::start(std::string& error) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (path_.size() >= sizeof a.sun_path) {
    error = path_ + ": socket path too long";
    return false;
  }
  std::memcpy(a.sun_path, path_.c_str(), path_.size() + 1);
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    error = std::string("status socket: ") + std::strerror(errno);
    return false;
  }
  ::unlink(path_.c_str());
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::chmod(path_.c_str(), 0660) != 0 ||
      ::listen(fd_, 8) != 0) {
    error = path_ + ": " + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  run_ = true;
  thread_ = std::thread([this] { serve(); });
  return true;
}

void StatusServer::stop() {
  run_ = false;
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(path_.c_str());
    fd_ = -1;
  }
}

void StatusServer::serve() {
  rt::make_thread_non_realtime();
  const Peer owner{static_cast<unsigned>(::geteuid()), static_cast<unsigned>(::getegid())};
  while (run_.load()) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const int c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (c < 0) continue;
    ucred cred{};
    socklen_t len = sizeof cred;
    Peer peer{0xFFFFFFFFu, 0xFFFFFFFFu};
    if (::getsockopt(c, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0)
      peer = Peer{static_cast<unsigned>(cred.uid), static_cast<unsigned>(cred.gid)};
    std::string line;
    char buf[256];
    for (int waited = 0; line.find('\n') == std::string::npos && line.size() < 1024 && waited < 10; ++waited) {
      pollfd q{c, POLLIN, 0};
      if (::poll(&q, 1, 100) <= 0) continue;
      const ssize_t n = ::read(c, buf, sizeof buf);
      if (n <= 0) break;
      line.append(buf, static_cast<std::size_t>(n));
    }
    const std::string reply = handle_status_request(line.substr(0, line.find('\n')), peer, owner, node_, stats_);
    std::size_t off = 0;
    while (off < reply.size()) {
      const ssize_t n = ::write(c, reply.data() + off, reply.size() - off);
      if (n <= 0) break;
      off += static_cast<std::size_t>(n);
    }
    ::close(c);
  }
}

}  // namespace delta::node
