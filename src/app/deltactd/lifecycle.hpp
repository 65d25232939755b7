#pragma once
// deltactd's life around the node: one instance per CAN network, how the last run ended
// (the start policy), and what the exit status says. README "Operating the daemon" is
// the operator's side of it.
#include <string>

#include "delta/node/config.hpp"

namespace delta::daemon {

/// Exit statuses of deltactd (systemd shows them as status=N; 0 is the only success).
enum ExitStatus : int {
  kExitClean = 0,       ///< stopped on request (signal, --duration), drives left quiet, no fault
  kExitStartup = 1,     ///< start-up failed: another instance, bus, real time, files, socket
  kExitConfig = 2,      ///< the command line or the configuration is wrong (nothing started)
  kExitFault = 3,       ///< stopped while in fault (or the controlled stop did not finish)
  kExitBootFailed = 4,  ///< a drive failed its boot: no drive was started; the daemon ended itself
};
const char* exit_status_text(int status);

/// How a run ended, for its exit status.
struct RunEnd {
  bool boot_failed = false;     ///< the boot failed (the daemon ended itself)
  bool in_fault = false;        ///< in fault when the stop was asked or at its end
  bool stop_timed_out = false;  ///< the controlled stop did not finish in its time
};
int exit_status(const RunEnd& e);

/// One NMT master per CAN network: a lock on the bus interface, held from before the
/// bus is opened to the process's end (the kernel releases it when the process dies,
/// SIGKILL included). It is an abstract unix socket ("\0delta-ct/bus/IFACE"), the same
/// for every user and sandbox in the network namespace, where the interface lives;
/// a second instance connects to it to learn the holder's pid (SO_PEERCRED).
class BusLock {
 public:
  BusLock() = default;
  ~BusLock();
  BusLock(const BusLock&) = delete;
  BusLock& operator=(const BusLock&) = delete;
  /// False with the reason (naming the holder's pid) if another process holds it.
  bool acquire(const std::string& iface, std::string& error);
  /// Accepts and closes the connections of instances that asked who holds the lock
  /// (call now and then; never blocks).
  void drain() noexcept;
  [[nodiscard]] bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

/// How the last run of this robot ended, from the state file.
enum class LastRun { None, Clean, Unclean };
struct LastRunInfo {
  LastRun kind = LastRun::None;
  std::string line;  ///< the file's text (one line), for the log
};
/// The state file: status.state_file, else $STATE_DIRECTORY/deltactd.state (systemd's
/// StateDirectory=), else "" (no state file: every launch counts as a first one).
std::string state_file_path(const node::NodeConfig& cfg);
LastRunInfo read_last_run(const std::string& path);
/// Replaces the file's content with `line` (write to PATH.tmp, fsync, rename).
bool write_run_state(const std::string& path, const std::string& line, std::string& error);
/// Does the daemon start the robot at launch?
bool start_at_launch(node::StartPolicy p, LastRun last);

}  // namespace delta::daemon
