// The daemon as operators, scripts and neighbours meet it: deltactd-sim (deltactd's own
// code on an in-process bus with simulated drives, tests/daemon/deltactd_sim.cpp) run as
// a subprocess, talked to through its status socket and deltactl, stopped by signals.
// Each test names the behaviour it holds the daemon to; README "Operating the daemon" is
// the contract. Times here are bounds on things that happen or not (a reply at all, an
// exit at all), generous for a loaded machine, never performance figures.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
}

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

/// A directory of its own per test: the configuration, the socket, captures, logs; kept
/// only when the test failed (to look at), removed otherwise.
struct TestDir {
  std::string path;
  TestDir() {
    const auto* t = ::testing::UnitTest::GetInstance()->current_test_info();
    path = ::testing::TempDir() + "deltactd-" + t->name() + "-" + std::to_string(::getpid());
    const std::string cmd = "rm -rf '" + path + "' && mkdir -p '" + path + "'";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
  }
  ~TestDir() {
    if (::testing::Test::HasFailure()) return;
    const std::string cmd = "rm -rf '" + path + "'";
    (void)std::system(cmd.c_str());
  }
  TestDir(const TestDir&) = delete;
  TestDir& operator=(const TestDir&) = delete;
};

/// A slow, gentle trajectory around the home pose at the 10 ms period: `seconds` long.
void write_trajectory(const std::string& path, double seconds) {
  std::ofstream f(path);
  f << "t,x,y,z,phi\n";
  const int n = static_cast<int>(seconds / 0.01);
  for (int k = 0; k <= n; ++k) {
    const double t = 0.01 * k;
    char b[160];
    std::snprintf(b, sizeof b, "%.6f,%.9f,0,%.9f,0\n", t, 0.01 * std::sin(2.0 * M_PI * 0.25 * t),
                  -0.7556 - 0.005 * (1.0 - std::cos(2.0 * M_PI * 0.25 * t)));
    f << b;
  }
}

/// Options of one daemon's configuration.
struct DaemonOptions {
  std::string start_on_launch = "always";
  std::string telemetry;  // path or ""
  bool state_file = true;
  double trajectory_s = 60.0;
  std::string extra_control;  // more keys of control:, e.g. "payload_rate: 0, "
};

/// The robot part of config/delta.yaml and the node part of the test.
std::string make_config(const std::string& dir, const DaemonOptions& s) {
  const std::string all = read_text(DELTA_CONFIG_YAML);
  const std::string robot = all.substr(0, all.find("# ---- the controller node"));
  write_trajectory(dir + "/traj.csv", s.trajectory_s);
  std::string y = robot;
  y += "bus: {interface: sim, period_us: 10000, heartbeat_ms: 50, boot_timeout_ms: 1000, sdo_timeout_ms: 1000}\n";
  y += "drives:\n";
  for (int i = 1; i <= 4; ++i)
    y += "  - {name: d" + std::to_string(i) + ", node_id: " + std::to_string(i) +
         ", gear_ratio: 10, heartbeat_ms: 50, heartbeat_timeout_ms: 2000, consumer_heartbeat_ms: 1000}\n";
  y += "control: {mode: csp_torque, feedback_timeout_cycles: 50, " + s.extra_control + "start_on_launch: " +
       s.start_on_launch + "}\n";
  y += "pose_input: {source: file, file: \"" + dir + "/traj.csv\"}\n";
  y += "status: {socket: \"" + dir + "/status.sock\"" + (s.state_file ? ", state_file: \"" + dir + "/state\"" : "") + "}\n";
  if (!s.telemetry.empty()) y += "telemetry: {path: \"" + s.telemetry + "\", capacity: 64}\n";
  y += "rt: {priority: 0, lock_memory: false, stack_prefault_kib: 16, heap_prefault_kib: 0}\n";
  write_text(dir + "/robot.yaml", y);
  return dir + "/robot.yaml";
}

/// The interface name (the bus lock) of this test process: tests running at the same
/// time in other processes do not share it.
std::string iface() { return "sim" + std::to_string(::getpid()); }

/// A deltactd-sim subprocess.
class Daemon {
 public:
  Daemon(std::string dir, std::string name = "daemon") : dir_(std::move(dir)), name_(std::move(name)) {}
  ~Daemon() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
    }
  }
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  void start(const std::string& config, std::vector<std::string> args = {},
             std::map<std::string, std::string> env = {}) {
    log_ = dir_ + "/" + name_ + ".log";
    env.emplace("DELTA_SIM_CAPTURE", dir_ + "/" + name_ + ".bus");
    env.emplace("DELTA_SIM_REPORT", dir_ + "/" + name_ + ".report");
    std::vector<std::string> argv = {DELTACTD_SIM, "--config", config, "--iface", iface()};
    argv.insert(argv.end(), args.begin(), args.end());
    pid_ = ::fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0) {
      const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      ::execv(a[0], a.data());
      ::_exit(127);
    }
  }
  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] std::string log() const { return read_text(log_); }
  [[nodiscard]] std::string bus() const { return read_text(dir_ + "/" + name_ + ".bus"); }
  [[nodiscard]] std::string report() const { return read_text(dir_ + "/" + name_ + ".report"); }
  [[nodiscard]] bool alive() const { return pid_ > 0 && ::waitpid(pid_, nullptr, WNOHANG) == 0; }

  /// Until the log holds `text` (false after `timeout_s` or when the daemon ended).
  bool wait_log(const std::string& text, double timeout_s = 20.0) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end) {
      if (contains(log(), text)) return true;
      if (pid_ <= 0) return false;  // ended already
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        status_ = st;
        pid_ = -1;
        return contains(log(), text);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  /// To the daemon only: never with a pid <= 0 (kill(-1) would signal every process).
  void signal(int s) {
    ASSERT_GT(pid_, 0) << "the daemon has ended already: " << log();
    ASSERT_EQ(::kill(pid_, s), 0);
  }
  /// The exit: "exit N", "signal N", or "hung" (then killed) after `timeout_s`.
  std::string wait_exit(double timeout_s = 20.0) {
    if (pid_ > 0) {
      const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
      int st = 0;
      for (;;) {
        if (::waitpid(pid_, &st, WNOHANG) == pid_) break;
        if (Clock::now() >= end) {
          ::kill(pid_, SIGKILL);
          ::waitpid(pid_, &st, 0);
          pid_ = -1;
          return "hung";
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      status_ = st;
      pid_ = -1;
    }
    if (WIFEXITED(status_)) return "exit " + std::to_string(WEXITSTATUS(status_));
    if (WIFSIGNALED(status_)) return "signal " + std::to_string(WTERMSIG(status_));
    return "?";
  }

 private:
  std::string dir_, name_, log_;
  pid_t pid_ = -1;
  int status_ = 0;
};

/// deltactl with `args`: its exit status and output.
std::pair<int, std::string> deltactl(const std::string& dir, const std::string& args) {
  const std::string out = dir + "/deltactl.out";
  const std::string cmd = std::string(DELTACTL) + " --socket '" + dir + "/status.sock' " + args + " >'" + out + "' 2>&1";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, read_text(out)};
}

int connect_to(const std::string& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    if (fd >= 0) ::close(fd);
    return -1;
  }
  return fd;
}

/// Every frame of a candump -L capture whose "ID#DATA" starts with `prefix`.
int count_frames(const std::string& capture, const std::string& prefix) {
  std::istringstream in(capture);
  std::string t, ifc, f;
  int n = 0;
  while (in >> t >> ifc >> f)
    if (f.rfind(prefix, 0) == 0) ++n;
  return n;
}

/// Running, every drive enabled (the log says why not).
::testing::AssertionResult up(Daemon& d) {
  if (d.wait_log("all drives in operation enabled: ready")) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "not running with every drive enabled:\n" << d.log();
}

/// Each drive of the report as the daemon left it: nmt pre-operational, not enabled,
/// consumer heartbeat off, no EMCY after the exit.
void expect_quiet(const Daemon& d, int drives = 4) {
  const std::string r = d.report();
  std::istringstream in(r);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    EXPECT_TRUE(contains(line, "nmt pre-operational")) << line;
    EXPECT_FALSE(contains(line, "operation enabled")) << line;
    EXPECT_TRUE(contains(line, "consumer 0x00000000")) << line;
    EXPECT_TRUE(contains(line, "emcy_after_exit none")) << line;
  }
  EXPECT_EQ(n, drives) << r;
}

}  // namespace

// ---- item 1: a status client that hangs up early ----------------------------------------

TEST(Daemon, StatusClientsThatHangUpEarlyDoNotEndIt) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}));
  ASSERT_TRUE(up(d));
  for (int k = 0; k < 20; ++k) {  // ask and go away before the reply; or connect and go
    const int fd = connect_to(dir + "/status.sock");
    ASSERT_GE(fd, 0);
    if (k % 2 == 0) {
      ASSERT_EQ(::write(fd, "status\n", 7), 7);
    }
    ::close(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(d.alive()) << d.log();
  const auto [rc, out] = deltactl(dir, "status");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_TRUE(contains(out, "state: running")) << out;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
}

// ---- item 6: SIGHUP ---------------------------------------------------------------------

TEST(Daemon, SighupIsAControlledStop) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}));
  ASSERT_TRUE(up(d));
  d.signal(SIGHUP);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
  EXPECT_TRUE(contains(d.log(), "stopping (SIGHUP): controlled stop, then disable")) << d.log();
  EXPECT_TRUE(contains(d.log(), "controlled stop complete")) << d.log();
}

// ---- item 2: idle clients, too many clients, time-outs -----------------------------------

TEST(Daemon, SilentClientsDoNotHoldOffACommand) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}));
  ASSERT_TRUE(up(d));
  std::vector<int> idle;
  for (int k = 0; k < 12; ++k) idle.push_back(connect_to(dir + "/status.sock"));
  for (int fd : idle) ASSERT_GE(fd, 0);
  const auto [rc, out] = deltactl(dir, "stop");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(out.rfind("ok stopping: controlled stop along the path", 0), 0u) << out;
  // The silent ones had not been answered yet when the stop was: each gets its own
  // "no request" reply later.
  for (int fd : idle) {
    pollfd p{fd, POLLIN, 0};
    ASSERT_GT(::poll(&p, 1, 5000), 0);
    char b[256] = {};
    ASSERT_GT(::read(fd, b, sizeof b - 1), 0);
    EXPECT_EQ(std::string(b).rfind("error: no request within", 0), 0u) << b;
    ::close(fd);
  }
  EXPECT_TRUE(d.wait_log("controlled stop complete")) << d.log();
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
}

TEST(Daemon, MoreClientsThanItServesAreToldBusy) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}));
  ASSERT_TRUE(up(d));
  std::vector<int> idle;
  for (int k = 0; k < 16; ++k) idle.push_back(connect_to(dir + "/status.sock"));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // all taken in
  const auto [rc, out] = deltactl(dir, "status");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_EQ(out.rfind("error: busy", 0), 0u) << out;
  for (int fd : idle) ::close(fd);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(deltactl(dir, "status").first, 0);
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
}

// ---- item 3: every reply says what happened; a stop during the boot stops --------------

TEST(Daemon, StopDuringTheBootKeepsTheDrivesFromStarting) {
  const TestDir td;
  const std::string& dir = td.path;
  DaemonOptions s;
  s.start_on_launch = "never";
  Daemon d(dir);
  d.start(make_config(dir, s));
  ASSERT_TRUE(d.wait_log("waiting for deltactl start")) << d.log();
  auto [rc1, out1] = deltactl(dir, "start");
  EXPECT_EQ(rc1, 0) << out1;
  EXPECT_EQ(out1.rfind("ok starting: booting and enabling the drives", 0), 0u) << out1;
  // The boot takes dozens of SDO transfers (a cycle each): the stop comes in the middle.
  auto [rc2, out2] = deltactl(dir, "stop");
  EXPECT_EQ(rc2, 0) << out2;
  EXPECT_EQ(out2, "ok stopped: boot abandoned: no drive started or enabled (state idle)\n");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // long past the boot's length
  auto [rc3, out3] = deltactl(dir, "status");
  EXPECT_TRUE(contains(out3, "state: idle")) << out3;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
  const std::string bus = d.bus();
  EXPECT_EQ(count_frames(bus, "000#01"), 0) << "an NMT start went out";
  for (const char* rpdo : {"201#", "202#", "203#", "204#"}) EXPECT_EQ(count_frames(bus, rpdo), 0) << rpdo;
}

TEST(Daemon, RepliesSayWhatHappenedAndDeltactlExitsAccordingly) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}));
  ASSERT_TRUE(up(d));
  auto r = deltactl(dir, "start");
  EXPECT_EQ(r, (std::pair<int, std::string>{0, "ok running: following the poses already (state running)\n"}));
  r = deltactl(dir, "reset");
  EXPECT_EQ(r, (std::pair<int, std::string>{0, "ok no-fault: no fault to reset (state running)\n"}));
  r = deltactl(dir, "stop");
  EXPECT_EQ(r.first, 0) << r.second;
  r = deltactl(dir, "start");  // while the stop runs, or once stopped: one of the two, each said
  EXPECT_TRUE(r == (std::pair<int, std::string>{3, "refused: start: a controlled stop is under way; start again once stopped (state stopping)\n"}) ||
              r == (std::pair<int, std::string>{0, "ok resuming: following the poses again from the start (state running)\n"}))
      << r.first << " " << r.second;
  r = deltactl(dir, "fly");
  EXPECT_NE(r.first, 0);  // deltactl refuses it itself
  r = deltactl(dir, "payload 0x10");
  EXPECT_EQ(r.first, 1) << r.second;
  EXPECT_EQ(r.second.rfind("error: payload needs one finite decimal number", 0), 0u) << r.second;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
}

// ---- item 7: exit statuses, and log lines that tell the truth -----------------------------

TEST(Daemon, StoppedInFaultExitsThreeAndSaysSo) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}), {}, {{"DELTA_SIM_FAULT", "2:3.0"}});
  ASSERT_TRUE(up(d));
  ASSERT_TRUE(d.wait_log("fault: drives quick-stopped or disabled")) << d.log();
  auto r = deltactl(dir, "start");
  EXPECT_EQ(r, (std::pair<int, std::string>{3, "refused: start: in fault; reset first (state fault)\n"}));
  r = deltactl(dir, "stop");
  EXPECT_EQ(r.first, 0) << r.second;
  EXPECT_EQ(r.second.rfind("ok fault:", 0), 0u) << r.second;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 3") << d.log();
  const std::string log = d.log();
  EXPECT_TRUE(contains(log, "in fault: the drives are quick-stopped or disabled already")) << log;
  EXPECT_FALSE(contains(log, "controlled stop, then disable")) << log;
  EXPECT_TRUE(contains(log, "exit status 3: stopped in fault")) << log;
}

TEST(Daemon, ConfigurationErrorExitsTwo) {
  const TestDir td;
  const std::string& dir = td.path;
  write_text(dir + "/bad.yaml", "bus: {period_us: 4000, colour: blue}\n");
  Daemon d(dir);
  d.start(dir + "/bad.yaml");
  EXPECT_EQ(d.wait_exit(), "exit 2") << d.log();
  Daemon e(dir, "cli");
  e.start(dir + "/bad.yaml", {"--no-such-flag"});
  EXPECT_EQ(e.wait_exit(), "exit 2") << e.log();
}

// ---- §5 of the CiA 402 drive's findings: the drives as a failed boot and an exit leave them

TEST(Daemon, AFailedBootStartsNoDriveExitsFourAndLeavesThemQuiet) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}), {}, {{"DELTA_SIM_NODES", "1,2,3"}, {"DELTA_SIM_LINGER_MS", "1600"}});
  EXPECT_EQ(d.wait_exit(30), "exit 4") << d.log();
  const std::string log = d.log();
  EXPECT_TRUE(contains(log, "node 4: no boot-up message within the boot time-out")) << log;
  EXPECT_TRUE(contains(log, "exit status 4: boot failed")) << log;
  EXPECT_TRUE(contains(log, "drives left quiet: d1 (node 1): not enabled by this run, heartbeat consumer off, "
                            "pre-operational")) << log;
  EXPECT_TRUE(contains(log, "d4 (node 4): never heard, left alone")) << log;
  const std::string bus = d.bus();
  EXPECT_EQ(count_frames(bus, "000#01"), 0) << "an NMT start went out";
  EXPECT_GT(count_frames(bus, "601#2316100100000000"), 0) << "no 0x1016:1 = 0 to drive 1";
  EXPECT_GT(count_frames(bus, "000#8001"), 0) << "no NMT pre-operational to drive 1";
  expect_quiet(d, 3);
}

TEST(Daemon, AnSdoAbortAtBootExitsFour) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}), {}, {{"DELTA_SIM_SDO_ABORT", "3:6060:06090030"}, {"DELTA_SIM_LINGER_MS", "1600"}});
  EXPECT_EQ(d.wait_exit(30), "exit 4") << d.log();
  EXPECT_TRUE(contains(d.log(), "0x6060")) << d.log();
  EXPECT_EQ(count_frames(d.bus(), "000#01"), 0) << "an NMT start went out";
  expect_quiet(d, 4);
}

TEST(Daemon, ACleanExitLeavesTheDrivesQuiet) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}), {}, {{"DELTA_SIM_LINGER_MS", "1600"}});
  ASSERT_TRUE(up(d));
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
  EXPECT_TRUE(contains(d.log(), "drives left quiet: d1 (node 1): disabled, heartbeat consumer off, pre-operational"))
      << d.log();
  expect_quiet(d, 4);
}

// ---- item 4: the socket path and a second instance ----------------------------------------

TEST(Daemon, ASecondInstanceOnTheSameBusIsRefusedBeforeItTouchesIt) {
  const TestDir td;
  const std::string& dir = td.path;
  const std::string cfg = make_config(dir, DaemonOptions{});
  Daemon a(dir, "first");
  a.start(cfg);
  ASSERT_TRUE(up(a));
  Daemon b(dir, "second");
  b.start(cfg);
  EXPECT_EQ(b.wait_exit(), "exit 1") << b.log();
  EXPECT_TRUE(contains(b.log(), "process " + std::to_string(a.pid()) + " (uid")) << b.log();
  EXPECT_TRUE(contains(b.log(), "is the CANopen master on this bus already")) << b.log();
  // The first one runs on, reachable, its socket in place.
  const auto [rc, out] = deltactl(dir, "status");
  EXPECT_TRUE(contains(out, "state: running")) << out;
  a.signal(SIGTERM);
  EXPECT_EQ(a.wait_exit(), "exit 0") << a.log();
}

TEST(Daemon, ASocketPathThatIsAnotherFileIsRefusedAndKept) {
  const TestDir td;
  const std::string& dir = td.path;
  const std::string cfg = make_config(dir, DaemonOptions{});
  write_text(dir + "/status.sock", "precious\n");
  Daemon d(dir);
  d.start(cfg);
  EXPECT_EQ(d.wait_exit(), "exit 1") << d.log();
  EXPECT_TRUE(contains(d.log(), "exists and is not a socket: refusing to replace it")) << d.log();
  EXPECT_EQ(read_text(dir + "/status.sock"), "precious\n");
  EXPECT_EQ(count_frames(d.bus(), ""), count_frames(d.bus(), "7"));  // nothing but the drives' boot-up
}

TEST(Daemon, AStaleSocketIsTakenOver) {
  const TestDir td;
  const std::string& dir = td.path;
  const std::string cfg = make_config(dir, DaemonOptions{});
  {  // a socket nobody listens on any more (its daemon was killed)
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    const std::string p = dir + "/status.sock";
    std::memcpy(a.sun_path, p.c_str(), p.size() + 1);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ::close(fd);
  }
  Daemon d(dir);
  d.start(cfg);
  ASSERT_TRUE(up(d));
  EXPECT_TRUE(contains(d.log(), "removed a stale socket")) << d.log();
  EXPECT_EQ(deltactl(dir, "status").first, 0);
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
  struct stat st {};
  EXPECT_NE(::lstat((dir + "/status.sock").c_str(), &st), 0) << "its own socket is removed at the exit";
}

// ---- item 8: drop counters; a stalled telemetry reader -----------------------------------

TEST(Daemon, AStalledTelemetryReaderDoesNotHoldUpTheExit) {
  const TestDir td;
  const std::string& dir = td.path;
  const std::string fifo = dir + "/telemetry.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);  // opened, never read
  ASSERT_GE(reader, 0);
  DaemonOptions s;
  s.telemetry = fifo;
  Daemon d(dir);
  d.start(make_config(dir, s));
  ASSERT_TRUE(up(d));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the pipe (64 KiB) and the buffer fill
  auto [rc, out] = deltactl(dir, "status");
  EXPECT_TRUE(contains(out, "counters: faults 0, guard interventions 0; dropped: telemetry records ")) << out;
  auto [rcj, json] = deltactl(dir, "status --json");
  EXPECT_TRUE(contains(json, "\"dropped\":{\"telemetry\":")) << json;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(15), "exit 0") << d.log();
  EXPECT_TRUE(contains(d.log(), "counters: 0 faults, ")) << d.log();
  ::close(reader);
}

TEST(Daemon, AReaderThatGoesAwayIsNoCrash) {
  const TestDir td;
  const std::string& dir = td.path;
  const std::string fifo = dir + "/telemetry.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  DaemonOptions s;
  s.telemetry = fifo;
  Daemon d(dir);
  d.start(make_config(dir, s));
  ASSERT_TRUE(up(d));
  char b[4096];
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_GT(::read(reader, b, sizeof b), 0);  // the CSV flows
  ::close(reader);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_TRUE(d.alive()) << d.log();
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
}

TEST(Daemon, AnExistingTelemetryFileIsKeptWhenTheStartFails) {
  const TestDir td;
  const std::string& dir = td.path;
  DaemonOptions s;
  s.telemetry = dir + "/telemetry.csv";
  const std::string cfg = make_config(dir, s);
  write_text(s.telemetry, "yesterday's run\n");
  write_text(dir + "/status.sock", "a file\n");  // the start fails at the socket
  Daemon d(dir);
  d.start(cfg);
  EXPECT_EQ(d.wait_exit(), "exit 1") << d.log();
  EXPECT_EQ(read_text(s.telemetry), "yesterday's run\n");
}

// ---- item 10: the start at launch ---------------------------------------------------------

TEST(Daemon, AfterACrashItWaitsForTheOperator) {
  const TestDir td;
  const std::string& dir = td.path;
  DaemonOptions s;
  s.start_on_launch = "after_clean_exit";
  const std::string cfg = make_config(dir, s);
  {  // the first launch starts
    Daemon d(dir, "first");
    d.start(cfg);
    ASSERT_TRUE(up(d));
    d.signal(SIGKILL);  // a crash
    EXPECT_EQ(d.wait_exit(), "signal 9");
  }
  EXPECT_EQ(read_text(dir + "/state").rfind("running pid ", 0), 0u) << read_text(dir + "/state");
  {  // the next one waits: nothing goes to the drives until the operator's start
    Daemon d(dir, "second");
    d.start(cfg);
    ASSERT_TRUE(d.wait_log("waiting for deltactl start: the last run did not end cleanly")) << d.log();
    ASSERT_TRUE(d.wait_log("ready: idle (waiting for deltactl start)")) << d.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    EXPECT_EQ(count_frames(d.bus(), "000#"), 0) << "NMT before the operator's start";
    EXPECT_EQ(count_frames(d.bus(), "601#"), 0) << "SDO before the operator's start";
    EXPECT_TRUE(contains(deltactl(dir, "status").second, "state: idle"));
    EXPECT_EQ(deltactl(dir, "start").first, 0);
    ASSERT_TRUE(up(d));
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
  }
  EXPECT_EQ(read_text(dir + "/state"), "clean exit\n");
  {  // after a clean exit it starts again by itself
    Daemon d(dir, "third");
    d.start(cfg);
    ASSERT_TRUE(up(d));
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
  }
}

TEST(Daemon, StartPolicyAlwaysStartsAfterACrashAndNeverWaits) {
  const TestDir td;
  const std::string& dir = td.path;
  write_text(dir + "/state", "running pid 1 robot.yaml\n");  // as a crash leaves it
  {
    DaemonOptions s;
    s.start_on_launch = "always";
    Daemon d(dir, "always");
    d.start(make_config(dir, s));
    ASSERT_TRUE(up(d));
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
  }
  {
    DaemonOptions s;
    s.start_on_launch = "never";
    Daemon d(dir, "never");
    d.start(make_config(dir, s));
    ASSERT_TRUE(d.wait_log("waiting for deltactl start (control.start_on_launch: never)")) << d.log();
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
    EXPECT_EQ(count_frames(d.bus(), "000#01"), 0);
  }
}

// ---- item 9: the payload ramp, through the socket -----------------------------------------

TEST(Daemon, APayloadChangeIsAcknowledgedWithItsRamp) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}));
  ASSERT_TRUE(up(d));
  const auto [rc, out] = deltactl(dir, "payload 16");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(out.rfind("ok payload: belief ramps from ", 0), 0u) << out;
  EXPECT_TRUE(contains(out, " to 16 kg at 20 kg/s, ")) << out;
  EXPECT_TRUE(contains(deltactl(dir, "status").second, "(ramping to 16 kg)"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_TRUE(contains(deltactl(dir, "status").second, "payload: 16 kg  cycles")) << deltactl(dir, "status").second;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
}

// ---- what held up, kept so --------------------------------------------------------------

TEST(Daemon, SigtermDuringTheBootAndSigintTwiceEndCleanly) {
  const TestDir td;
  const std::string& dir = td.path;
  {
    Daemon d(dir, "boot");
    d.start(make_config(dir, DaemonOptions{}));
    ASSERT_TRUE(d.wait_log("state 0 -> 1")) << d.log();  // booting
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
    EXPECT_TRUE(contains(d.log(), "stopping (SIGTERM) in booting: nothing moves")) << d.log();
    EXPECT_EQ(count_frames(d.bus(), "000#01"), 0) << "an NMT start went out after the stop";
  }
  {
    Daemon d(dir, "twice");
    d.start(make_config(dir, DaemonOptions{}));
    ASSERT_TRUE(up(d));
    d.signal(SIGINT);
    d.signal(SIGINT);
    EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
    EXPECT_TRUE(contains(d.log(), "controlled stop complete")) << d.log();
  }
}

TEST(Daemon, AMissingConfigurationFileIsOneClearLine) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(dir + "/nowhere.yaml");
  EXPECT_EQ(d.wait_exit(), "exit 2") << d.log();
  const std::string log = d.log();
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  EXPECT_TRUE(contains(log, "nowhere.yaml")) << log;
}

TEST(Daemon, OversizedAndBadRequestsAreRefused) {
  const TestDir td;
  const std::string& dir = td.path;
  Daemon d(dir);
  d.start(make_config(dir, DaemonOptions{}));
  ASSERT_TRUE(up(d));
  const int fd = connect_to(dir + "/status.sock");
  const std::string big(5000, 'x');
  (void)::send(fd, big.data(), big.size(), MSG_NOSIGNAL);
  std::string r;
  char b[512];
  for (ssize_t n; (n = ::read(fd, b, sizeof b)) > 0;) r.append(b, static_cast<std::size_t>(n));
  ::close(fd);
  EXPECT_EQ(r, "error: request longer than 1024 bytes\n");
  for (const char* v : {"nan", "inf", "1e400", "abc", "-1", "21"}) {
    const auto [rc, out] = deltactl(dir, std::string("payload ") + v);
    EXPECT_EQ(rc, 1) << v << ": " << out;
    EXPECT_EQ(out.rfind("error: payload", 0), 0u) << v << ": " << out;
  }
  EXPECT_TRUE(contains(deltactl(dir, "status").second, "payload: 0 kg  cycles")) << "the belief unchanged";
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(), "exit 0") << d.log();
}

TEST(Daemon, WaitingWithoutAStatusSocketIsRefused) {
  const TestDir td;
  const std::string& dir = td.path;
  DaemonOptions o;
  o.start_on_launch = "never";
  const std::string cfg = make_config(dir, o);
  // the same configuration without its status socket
  std::string y = read_text(cfg);
  y = y.substr(0, y.find("status: {")) + "status: {socket: \"\"}\n" + y.substr(y.find("\n", y.find("status: {")) + 1);
  write_text(cfg, y);
  Daemon d(dir);
  d.start(cfg);
  EXPECT_EQ(d.wait_exit(), "exit 1") << d.log();
  EXPECT_TRUE(contains(d.log(), "there is no status socket to take it")) << d.log();
  EXPECT_EQ(count_frames(d.bus(), "000#"), 0);
}
