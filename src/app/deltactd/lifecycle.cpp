#include "lifecycle.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace delta::daemon {

const char* exit_status_text(int status) {
  switch (status) {
    case kExitClean: return "clean stop";
    case kExitStartup: return "start-up failed";
    case kExitConfig: return "configuration error";
    case kExitFault: return "stopped in fault";
    case kExitBootFailed: return "boot failed";
    default: return "?";
  }
}

int exit_status(const RunEnd& e) {
  if (e.boot_failed) return kExitBootFailed;
  if (e.in_fault || e.stop_timed_out) return kExitFault;
  return kExitClean;
}

namespace {

/// The abstract address of the lock of `iface` (sun_path[0] = 0); its length.
socklen_t lock_address(const std::string& iface, sockaddr_un& a) {
  a = sockaddr_un{};
  a.sun_family = AF_UNIX;
  const std::string name = "delta-ct/bus/" + iface;
  const std::size_t n = std::min(name.size(), sizeof a.sun_path - 1);
  std::memcpy(a.sun_path + 1, name.data(), n);
  return static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + n);
}

}  // namespace

BusLock::~BusLock() {
  if (fd_ >= 0) ::close(fd_);
}

bool BusLock::acquire(const std::string& iface, std::string& error) {
  sockaddr_un a;
  const socklen_t len = lock_address(iface, a);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    error = std::string("bus lock: ") + std::strerror(errno);
    return false;
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), len) == 0 && ::listen(fd, 16) == 0) {
    fd_ = fd;
    return true;
  }
  const int e = errno;
  ::close(fd);
  if (e != EADDRINUSE) {
    error = iface + ": bus lock: " + std::strerror(e);
    return false;
  }
  // Held: ask the holder who it is.
  std::string who = "another process";
  const int c = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (c >= 0) {
    if (::connect(c, reinterpret_cast<sockaddr*>(&a), len) == 0) {
      ucred cred{};
      socklen_t cl = sizeof cred;
      if (::getsockopt(c, SOL_SOCKET, SO_PEERCRED, &cred, &cl) == 0 && cred.pid > 0)
        who = "process " + std::to_string(cred.pid) + " (uid " + std::to_string(cred.uid) + ")";
    }
    ::close(c);
  }
  error = iface + ": " + who + " is the CANopen master on this bus already (one deltactd per CAN network): "
                                "refusing to start; nothing was sent";
  return false;
}

void BusLock::drain() noexcept {
  if (fd_ < 0) return;
  for (int c; (c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK)) >= 0;) ::close(c);
}

std::string state_file_path(const node::NodeConfig& cfg) {
  if (!cfg.status.state_file.empty()) return cfg.status.state_file;
  const char* dir = std::getenv("STATE_DIRECTORY");  // systemd: the unit's StateDirectory= (first one)
  if (dir == nullptr || *dir == '\0') return "";
  std::string d = dir;
  if (const auto colon = d.find(':'); colon != std::string::npos) d.resize(colon);
  return d + "/deltactd.state";
}

LastRunInfo read_last_run(const std::string& path) {
  LastRunInfo r;
  if (path.empty()) return r;
  std::ifstream f(path);
  if (!f) return r;  // no file: the first run
  std::getline(f, r.line);
  r.kind = r.line.rfind("clean", 0) == 0 ? LastRun::Clean : LastRun::Unclean;
  return r;
}

bool write_run_state(const std::string& path, const std::string& line, std::string& error) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = tmp + ": " + std::strerror(errno);
    return false;
  }
  const std::string text = line + "\n";
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd) == 0;
  const int e = errno;
  ::close(fd);
  if (!ok || ::rename(tmp.c_str(), path.c_str()) != 0) {
    error = path + ": " + std::strerror(ok ? errno : e);
    ::unlink(tmp.c_str());
    return false;
  }
  return true;
}

bool start_at_launch(node::StartPolicy p, LastRun last) {
  switch (p) {
    case node::StartPolicy::Always: return true;
    case node::StartPolicy::Never: return false;
    case node::StartPolicy::AfterCleanExit: return last != LastRun::Unclean;
  }
  return false;
}

}  // namespace delta::daemon
