// The status socket: a booted node answers status (text and JSON) through the real unix
// socket; commands that move the robot are refused for a peer outside the daemon's user
// and group (supplementary groups included) and accepted for the owner; a command is
// answered with what the control cycle did, or withdrawn if no cycle takes it; payload
// values are decimal numbers only; a peer that hangs up raises no SIGPIPE.
#include <gtest/gtest.h>
#include <grp.h>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <fstream>
#include <future>
#include <thread>

#include "delta/node/status.hpp"
#include "node_rig.hpp"

using namespace delta;
using namespace delta::node;
using namespace delta::node::test;

namespace {
const char* kYaml =
    "bus: {interface: vcan0, period_us: 4000}\n"
    "drives:\n"
    "  - {name: a, node_id: 1, gear_ratio: 10, heartbeat_ms: 20}\n"
    "  - {name: b, node_id: 2, gear_ratio: 10, heartbeat_ms: 20}\n"
    "  - {name: c, node_id: 3, gear_ratio: 10, heartbeat_ms: 20}\n"
    "  - {name: d, node_id: 4, gear_ratio: 10, heartbeat_ms: 20}\n"
    "control: {mode: csp_torque, start: {speed_max: 10}}\n";

int connect_to(const std::string& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << std::strerror(errno);
  return fd;
}

std::string ask(const std::string& path, const std::string& line) {
  const int fd = connect_to(path);
  EXPECT_EQ(::write(fd, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  std::string r;
  char b[4096];
  for (ssize_t n; (n = ::read(fd, b, sizeof b)) > 0;) r.append(b, static_cast<std::size_t>(n));
  ::close(fd);
  return r;
}

/// `request` answered while the rig's node is cycled on this thread.
std::string ask_while_cycling(Rig& r, const std::function<std::string()>& request) {
  auto f = std::async(std::launch::async, request);
  while (f.wait_for(std::chrono::milliseconds(0)) != std::future_status::ready) {
    r.step();
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return f.get();
}

const Peer kOwner{1000, 1000, {}};
}  // namespace

TEST(NodeStatus, SocketServesTextAndJson) {
  Rig r(kYaml, model::test_trajectory(0.0));
  r.node->request(kRequestStart);
  ASSERT_TRUE(r.reach(control::SupervisorState::Running, 1500));
  const std::string path = ::testing::TempDir() + "node_status_test.sock";
  ::unlink(path.c_str());
  StatusServer srv(path, *r.node, nullptr);
  std::string err;
  ASSERT_TRUE(srv.start(err)) << err;
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  const std::string text = ask(path, "status\n");
  EXPECT_NE(text.find("state: running"), std::string::npos) << text;
  EXPECT_NE(text.find("drive c (node 3): boot operational, NMT operational, CiA 402 operation enabled"), std::string::npos)
      << text;
  EXPECT_NE(text.find("counters: faults 0, guard interventions "), std::string::npos) << text;
  EXPECT_NE(text.find("dropped: telemetry records 0, log events 0, frames not sent 0"), std::string::npos) << text;
  char load[64];  // the budget of this configuration (20 ms heartbeats), as the master computed it
  std::snprintf(load, sizeof load, "load %.1f %%", 100.0 * canopen::bus_load(r.cfg.master).load);
  EXPECT_NE(text.find(load), std::string::npos) << text;
  const std::string json = ask(path, "status json\n");
  EXPECT_EQ(json.front(), '{');
  EXPECT_NE(json.find("\"state\":\"running\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"name\":\"d\",\"node\":4"), std::string::npos) << json;
  EXPECT_NE(json.find("\"faults\":0,\"guard_interventions\":"), std::string::npos) << json;
  EXPECT_NE(json.find("\"dropped\":{\"telemetry\":0,\"events\":0,\"tx\":0,\"sink\":0}"), std::string::npos) << json;
  // The test runs as the socket's owner: commands are accepted.
  EXPECT_EQ(ask(path, "payload 0.5\n").rfind("ok payload: belief ramps from 0 to 0.5 kg at 20 kg/s", 0), 0u);
  EXPECT_DOUBLE_EQ(r.node->controller().payload_target(), 0.5);
  EXPECT_EQ(ask(path, "fly\n").rfind("error: unknown request 'fly'", 0), 0u);
  // A command is answered once a cycle has taken it, with what it did.
  const std::string stop = ask_while_cycling(r, [&] { return ask(path, "stop\n"); });
  // (a robot at rest is stopped within the cycle that began the stop)
  EXPECT_TRUE(stop == "ok stopping: controlled stop along the path, then holding (state stopping)\n" ||
              stop == "ok stopping: controlled stop along the path, then holding (state stopped)\n")
      << stop;
  srv.stop();
  EXPECT_NE(::access(path.c_str(), F_OK), 0) << "the socket is removed";
}

TEST(NodeStatus, CommandsNeedTheOwnersUserOrGroup) {
  Rig r(kYaml, model::test_trajectory(0.0));
  const Peer stranger{1001, 1001, {1001, 27}}, group_member{1002, 1000, {}}, root{0, 0, {}};
  const Peer supplementary{1003, 1003, {1003, 1000}};  // usermod -aG: the group in the database
  EXPECT_EQ(handle_status_request("stop", stranger, kOwner, *r.node, nullptr).rfind("error: permission denied", 0), 0u);
  EXPECT_EQ(handle_status_request("payload 1", stranger, kOwner, *r.node, nullptr).rfind("error: permission denied", 0), 0u);
  EXPECT_EQ(handle_status_request("status", stranger, kOwner, *r.node, nullptr).rfind("state: idle", 0), 0u);
  EXPECT_EQ(handle_status_request("payload 1", group_member, kOwner, *r.node, nullptr).rfind("ok payload", 0), 0u);
  EXPECT_EQ(handle_status_request("payload 2", supplementary, kOwner, *r.node, nullptr).rfind("ok payload", 0), 0u);
  EXPECT_EQ(handle_status_request("payload -1", root, kOwner, *r.node, nullptr).rfind("error: payload -1 kg refused", 0), 0u);
  EXPECT_EQ(handle_status_request("payload x", root, kOwner, *r.node, nullptr).rfind("error: payload needs", 0), 0u);
  EXPECT_DOUBLE_EQ(r.node->controller().payload_target(), 2.0);
  // start is taken by the next cycle, and the reply says what it did
  const std::string reply = ask_while_cycling(r, [&] { return handle_status_request("start", kOwner, kOwner, *r.node, nullptr); });
  EXPECT_EQ(reply, "ok starting: booting and enabling the drives, then following the poses (state booting)\n");
  EXPECT_EQ(r.node->state(), control::SupervisorState::Booting);
}

TEST(NodeStatus, MayCommandSeesSupplementaryGroups) {
  const Peer owner{998, 997, {}};
  EXPECT_TRUE(may_command(Peer{0, 5, {}}, owner));         // root
  EXPECT_TRUE(may_command(Peer{998, 5, {}}, owner));       // the daemon's user
  EXPECT_TRUE(may_command(Peer{1000, 997, {}}, owner));    // primary group (newgrp)
  EXPECT_TRUE(may_command(Peer{1000, 1000, {1000, 24, 997}}, owner));  // usermod -aG
  EXPECT_FALSE(may_command(Peer{1000, 1000, {1000, 24, 27}}, owner));
  EXPECT_FALSE(may_command(Peer{1000, 1000, {}}, owner));
}

TEST(NodeStatus, UserGroupsComeFromTheGroupDatabase) {
  const std::vector<unsigned> g = user_groups(0, 0);  // root exists everywhere
  EXPECT_NE(std::find(g.begin(), g.end(), 0u), g.end());
  EXPECT_TRUE(user_groups(0xFFFFFFF0u, 12345).empty());  // no such user
}

TEST(NodeStatus, PayloadIsOneDecimalNumber) {
  using K = StatusRequest::Kind;
  EXPECT_EQ(parse_status_request("payload 16").kind, K::Payload);
  EXPECT_EQ(parse_status_request("payload 16").kg, 16.0);
  EXPECT_EQ(parse_status_request("payload 1.5e1 \r\n").kg, 15.0);
  const std::vector<std::string> bads = {"payload 0x10", "payload 0x1p4", std::string("payload 5\0junk", 14),
                                         "payload  5",   "payload +5",    "payload 5kg", "payload nan", "payload inf",
                                         "payload 1e400", "payload",      "payload ",    "payload12"};
  for (const std::string& bad : bads) {
    const StatusRequest r = parse_status_request(bad);
    EXPECT_EQ(r.kind, K::Invalid) << bad;
    EXPECT_EQ(r.error.back(), '\n');
    EXPECT_EQ(r.error.find('\0'), std::string::npos);
  }
  EXPECT_EQ(parse_status_request(std::string("status\0x", 8)).kind, K::Invalid);
  EXPECT_EQ(parse_status_request("").kind, K::Status);
  EXPECT_EQ(parse_status_request("status json").kind, K::StatusJson);
}

TEST(NodeStatus, ACommandNoCycleTakesIsWithdrawnAndNeverActedOn) {
  Rig r(kYaml, model::test_trajectory(0.0));
  // The loop does not run (a stalled SYNC, say): the start is withdrawn and says so ...
  const std::string reply = handle_status_request("start", kOwner, kOwner, *r.node, nullptr, 100);
  EXPECT_EQ(reply, "error: start not taken by the control loop within 100 ms: withdrawn, nothing done\n");
  // ... and the loop, running again, does not start the robot later.
  for (int k = 0; k < 20; ++k) r.step();
  EXPECT_EQ(r.node->state(), control::SupervisorState::Idle);
}

TEST(NodeStatus, OneCommandAtATime) {
  Rig r(kYaml, model::test_trajectory(0.0));
  const std::uint32_t a = r.node->post_command(OperatorCommand::Start);
  EXPECT_NE(a, 0u);
  EXPECT_EQ(r.node->post_command(OperatorCommand::Stop), 0u);  // the slot is taken
  r.step();
  CommandResult res;
  ASSERT_TRUE(r.node->command_result(a, res));
  EXPECT_EQ(res.outcome, control::CommandOutcome::Starting);
  EXPECT_FALSE(r.node->withdraw_command(a));  // taken: too late to withdraw
  const std::uint32_t b = r.node->post_command(OperatorCommand::Stop);
  EXPECT_NE(b, 0u);
  EXPECT_FALSE(r.node->command_result(b, res));
  EXPECT_TRUE(r.node->withdraw_command(b));
  r.step();
  EXPECT_EQ(r.node->state(), control::SupervisorState::Booting);  // the withdrawn stop did nothing
}

TEST(NodeStatus, APeerThatHangsUpRaisesNoSigpipe) {
  // In a child with SIGPIPE at its default (the process would die of it): many peers ask
  // and close before the reply.
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::signal(SIGPIPE, SIG_DFL);
    Rig r(kYaml, model::test_trajectory(0.0));
    const std::string path = ::testing::TempDir() + "node_status_pipe_" + std::to_string(::getpid()) + ".sock";
    ::unlink(path.c_str());
    StatusServer srv(path, *r.node, nullptr);
    std::string err;
    if (!srv.start(err)) ::_exit(2);
    for (int k = 0; k < 50; ++k) {
      const int fd = connect_to(path);
      const int one = 1;
      (void)::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &one, sizeof one);
      // The peers' own sends must not raise it either: the server closes a peer beyond the
      // ones it serves after its busy reply, maybe before that peer has written.
      (void)::send(fd, "status json\n", 12, MSG_NOSIGNAL);
      ::close(fd);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    srv.stop();
    ::_exit(0);
  }
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0)
      << (WIFSIGNALED(st) ? "killed by signal " + std::to_string(WTERMSIG(st)) : "exit " + std::to_string(WEXITSTATUS(st)));
}

TEST(NodeStatus, ASocketPathThatIsNoStaleSocketIsRefused) {
  Rig r(kYaml, model::test_trajectory(0.0));
  const std::string path = ::testing::TempDir() + "node_status_file_" + std::to_string(::getpid());
  { std::ofstream(path) << "keep me\n"; }
  StatusServer srv(path, *r.node, nullptr);
  std::string err;
  EXPECT_FALSE(srv.start(err));
  EXPECT_NE(err.find("exists and is not a socket"), std::string::npos) << err;
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "keep me");
  // a socket that a server still serves is not taken over either
  const std::string live = ::testing::TempDir() + "node_status_live_" + std::to_string(::getpid()) + ".sock";
  ::unlink(live.c_str());
  StatusServer a(live, *r.node, nullptr), b(live, *r.node, nullptr);
  ASSERT_TRUE(a.start(err)) << err;
  EXPECT_FALSE(b.start(err));
  EXPECT_NE(err.find("a running process serves this socket"), std::string::npos) << err;
  b.stop();  // b never made it: a's socket stays
  EXPECT_EQ(::access(live.c_str(), F_OK), 0);
  a.stop();
  ::unlink(path.c_str());
}

// Real users and groups, in a mount namespace of the test's own with its own /etc/passwd
// and /etc/group (root only): a member of the daemon's group by the group database
// (usermod -aG) may command; a user outside it may not, until it takes the group as its
// primary group (newgrp).
TEST(NodeStatus, RealUsersSupplementaryGroupMayCommand) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root (a mount namespace with test users in /etc/passwd and /etc/group)";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    auto die = [](int code) { ::_exit(code); };
    if (::unshare(CLONE_NEWNS) != 0 || ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) die(10);
    const std::string dir = ::testing::TempDir() + "node_status_users_" + std::to_string(::getpid());
    ::mkdir(dir.c_str(), 0755);
    { std::ofstream(dir + "/passwd") << "root:x:0:0:root:/root:/bin/sh\n"
                                        "dctd:x:61100:61100::/:/bin/false\n"
                                        "alice:x:61101:61101::/:/bin/false\n"
                                        "bob:x:61102:61102::/:/bin/false\n"; }
    { std::ofstream(dir + "/group") << "root:x:0:\ndctd:x:61100:alice\nalice:x:61101:\nbob:x:61102:\n"; }
    if (::mount((dir + "/passwd").c_str(), "/etc/passwd", nullptr, MS_BIND, nullptr) != 0 ||
        ::mount((dir + "/group").c_str(), "/etc/group", nullptr, MS_BIND, nullptr) != 0)
      die(11);
    Rig r(kYaml, model::test_trajectory(0.0));
    const std::string path = dir + "/status.sock";
    ::chmod(dir.c_str(), 0777);
    // The daemon's side: user dctd, group dctd (as User=/Group= of the unit).
    const pid_t srv_pid = ::fork();
    if (srv_pid == 0) {
      if (::setgroups(0, nullptr) != 0 || ::setgid(61100) != 0 || ::setuid(61100) != 0) ::_exit(12);
      StatusServer srv(path, *r.node, nullptr);
      std::string err;
      if (!srv.start(err)) ::_exit(13);
      std::this_thread::sleep_for(std::chrono::seconds(3));
      srv.stop();
      ::_exit(0);
    }
    // Once it listens (bound, mode 0660 set): open it to the test's clients; the check
    // that matters is the server's, from SO_PEERCRED and the group database.
    for (int k = 0; k < 300; ++k) {
      sockaddr_un a{};
      a.sun_family = AF_UNIX;
      std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
      const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
      const bool up = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
      ::close(fd);
      if (up) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::chmod(path.c_str(), 0666);
    // A client as user `uid` with primary group `gid`; the reply to a payload command.
    auto as = [&](unsigned uid, unsigned gid) {
      int fds[2];
      if (::pipe(fds) != 0) die(14);
      const pid_t c = ::fork();
      if (c == 0) {
        ::close(fds[0]);
        if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(uid) != 0) ::_exit(15);
        const std::string reply = ask(path, "payload 1\n");
        (void)::write(fds[1], reply.data(), reply.size());
        ::_exit(0);
      }
      ::close(fds[1]);
      std::string out;
      char b[512];
      for (ssize_t n; (n = ::read(fds[0], b, sizeof b)) > 0;) out.append(b, static_cast<std::size_t>(n));
      ::close(fds[0]);
      ::waitpid(c, nullptr, 0);
      return out;
    };
    const bool alice = as(61101, 61101).rfind("ok payload", 0) == 0;       // supplementary member
    const bool bob = as(61102, 61102).rfind("error: permission denied", 0) == 0;  // no member
    const bool bob_newgrp = as(61102, 61100).rfind("ok payload", 0) == 0;  // primary group dctd
    int st = 0;
    ::waitpid(srv_pid, &st, 0);
    (void)std::system(("rm -rf '" + dir + "'").c_str());
    ::_exit(alice && bob && bob_newgrp ? 0 : 20 + (alice ? 0 : 1) + (bob ? 0 : 2) + (bob_newgrp ? 0 : 4));
  }
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFEXITED(st));
  // Inside a chroot "/" is no mount point: no private mount namespace to bind the test's
  // user database into without it reaching the host's mounts.
  if (WEXITSTATUS(st) == 10) GTEST_SKIP() << "no private mount namespace here (\"/\" is no mount point: a chroot?)";
  EXPECT_EQ(WEXITSTATUS(st), 0) << "20 + 1: the supplementary member was refused, + 2: the stranger was let in, "
                                   "+ 4: the primary group was refused; 10-15: set-up";
}

// With control.payload_estimation on, status shows the belief and the online estimate
// (text and JSON, by the telemetry's names); off, the estimate is null.
TEST(NodeStatus, ShowsThePayloadBeliefAndEstimate) {
  std::string yaml = kYaml;
  yaml.replace(yaml.find("control: {"), 10, "control: {payload_estimation: report, ");
  Rig r(yaml, model::test_trajectory(0.0));
  r.node->request(kRequestStart);
  ASSERT_TRUE(r.reach(control::SupervisorState::Running, 1500));
  for (int k = 0; k < 300; ++k) r.step();  // moving: the estimate runs
  NodeStatus st;
  r.node->read_status(st);
  ASSERT_TRUE(std::isfinite(st.payload_est));
  EXPECT_GT(r.node->controller().payload_estimator().updates(), 100u);
  const std::string text = format_status_text(r.cfg, st, nullptr);
  char want[96];
  std::snprintf(want, sizeof want, "payload: 0 kg  estimate: %.17g kg (report)", st.payload_est);
  EXPECT_NE(text.find(want), std::string::npos) << text;
  const std::string json = format_status_json(r.cfg, st, nullptr);
  std::snprintf(want, sizeof want, "\"payload_estimation\":\"report\",\"payload_belief\":0,\"payload_est\":%.17g,",
                st.payload_est);
  EXPECT_NE(json.find(want), std::string::npos) << json;
  Rig off(kYaml, model::test_trajectory(0.0));
  NodeStatus so;
  off.node->read_status(so);
  EXPECT_NE(format_status_json(off.cfg, so, nullptr).find("\"payload_estimation\":\"off\",\"payload_belief\":0,\"payload_est\":null,"),
            std::string::npos);
  EXPECT_EQ(format_status_text(off.cfg, so, nullptr).find("estimate:"), std::string::npos);
}
