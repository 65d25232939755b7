// The status socket: a booted node answers status (text and JSON) through the real unix
// socket; commands that move the robot are refused for a peer with another user and
// group and accepted for the owner; payload values are checked.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>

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

std::string ask(const std::string& path, const std::string& line) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << std::strerror(errno);
  EXPECT_EQ(::write(fd, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  std::string r;
  char b[4096];
  for (ssize_t n; (n = ::read(fd, b, sizeof b)) > 0;) r.append(b, static_cast<std::size_t>(n));
  ::close(fd);
  return r;
}
}  // namespace

TEST(NodeStatus, SocketServesTextAndJson) {
  Rig r(kYaml, model::test_trajectory(0.0));
  r.node->request(kRequestStart);
  ASSERT_TRUE(r.reach(control::SupervisorState::Running, 1500));
  const std::string path = ::testing::TempDir() + "node_status_test.sock";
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
  char load[64];  // the budget of this configuration (20 ms heartbeats), as the master computed it
  std::snprintf(load, sizeof load, "load %.1f %%", 100.0 * canopen::bus_load(r.cfg.master).load);
  EXPECT_NE(text.find(load), std::string::npos) << text;
  const std::string json = ask(path, "status json\n");
  EXPECT_EQ(json.front(), '{');
  EXPECT_NE(json.find("\"state\":\"running\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"name\":\"d\",\"node\":4"), std::string::npos) << json;
  // The test runs as the socket's owner: commands are accepted.
  EXPECT_EQ(ask(path, "payload 0.5\n"), "ok\n");
  EXPECT_DOUBLE_EQ(r.node->controller().payload(), 0.5);
  EXPECT_EQ(ask(path, "fly\n").rfind("error: unknown request", 0), 0u);
  srv.stop();
}

TEST(NodeStatus, CommandsNeedTheOwnersUserOrGroup) {
  Rig r(kYaml, model::test_trajectory(0.0));
  const Peer owner{1000, 1000};
  const Peer stranger{1001, 1001}, group_member{1002, 1000}, root{0, 0};
  EXPECT_EQ(handle_status_request("stop", stranger, owner, *r.node, nullptr).rfind("error: permission denied", 0), 0u);
  EXPECT_EQ(handle_status_request("payload 1", stranger, owner, *r.node, nullptr).rfind("error: permission denied", 0), 0u);
  EXPECT_EQ(handle_status_request("status", stranger, owner, *r.node, nullptr).rfind("state: idle", 0), 0u);
  EXPECT_EQ(handle_status_request("payload 1", group_member, owner, *r.node, nullptr), "ok\n");
  EXPECT_EQ(handle_status_request("payload -1", root, owner, *r.node, nullptr).rfind("error: payload refused", 0), 0u);
  EXPECT_EQ(handle_status_request("payload x", root, owner, *r.node, nullptr).rfind("error: payload needs", 0), 0u);
  EXPECT_DOUBLE_EQ(r.node->controller().payload(), 1.0);
  // start is taken by the next cycle
  EXPECT_EQ(handle_status_request("start", owner, owner, *r.node, nullptr), "ok\n");
  r.step();
  EXPECT_EQ(r.node->state(), control::SupervisorState::Booting);
}
