#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "delta/rt/alloc_guard.hpp"
#include "delta/rt/notify.hpp"

using namespace delta::rt;

namespace {
// A stand-in for systemd's notification socket.
class FakeNotifySocket {
 public:
  FakeNotifySocket() {
    path_ = "/tmp/delta-rt-notify-" + std::to_string(getpid());
    unlink(path_.c_str());
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    path_.copy(a.sun_path, sizeof(a.sun_path) - 1);
    ok_ = fd_ >= 0 && bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
    setenv("NOTIFY_SOCKET", path_.c_str(), 1);
  }
  ~FakeNotifySocket() {
    unsetenv("NOTIFY_SOCKET");
    unsetenv("WATCHDOG_USEC");
    unsetenv("WATCHDOG_PID");
    if (fd_ >= 0) close(fd_);
    unlink(path_.c_str());
  }
  bool ok() const { return ok_; }
  std::string next() {
    char buf[512];
    const ssize_t n = recv(fd_, buf, sizeof(buf), MSG_DONTWAIT);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
};
}  // namespace

TEST(Notify, NoOpOutsideSystemd) {
  unsetenv("NOTIFY_SOCKET");
  Notifier n;
  EXPECT_FALSE(Notifier::available());
  EXPECT_FALSE(n.ready());
  EXPECT_FALSE(n.watchdog());
  LoopHealth h;
  Watchdog w(h);
  EXPECT_FALSE(w.enabled());
  h.beat();
  EXPECT_FALSE(w.poll(1));
}

TEST(Notify, SendsTheMessagesSystemdExpects) {
  FakeNotifySocket s;
  ASSERT_TRUE(s.ok());
  Notifier n;
  EXPECT_TRUE(Notifier::available());
  EXPECT_TRUE(n.ready());
  EXPECT_EQ(s.next(), "READY=1");
  EXPECT_TRUE(n.status("running\n4 drives"));
  EXPECT_EQ(s.next(), "STATUS=running 4 drives");
  EXPECT_TRUE(n.ready_with_status("enabled"));
  EXPECT_EQ(s.next(), "READY=1\nSTATUS=enabled");
  EXPECT_TRUE(n.watchdog());
  EXPECT_EQ(s.next(), "WATCHDOG=1");
  EXPECT_TRUE(n.stopping());
  EXPECT_EQ(s.next(), "STOPPING=1");
  EXPECT_EQ(s.next(), "");
}

TEST(WatchdogGate, FeedsOnlyAHealthyProgressingLoop) {
  constexpr std::int64_t kMs = 1'000'000;
  WatchdogGate g(200 * kMs);  // feeds at most every 100 ms
  EXPECT_FALSE(g.should_feed(0, 0, true));          // the loop has not run yet
  EXPECT_TRUE(g.should_feed(1 * kMs, 5, true));     // it runs
  EXPECT_FALSE(g.should_feed(50 * kMs, 60, true));  // too soon after the last feed
  EXPECT_TRUE(g.should_feed(101 * kMs, 110, true));
  EXPECT_FALSE(g.should_feed(300 * kMs, 110, true));  // stalled: heartbeat did not move
  EXPECT_FALSE(g.should_feed(400 * kMs, 500, false)); // moving but unhealthy
  EXPECT_TRUE(g.should_feed(500 * kMs, 600, true));   // recovered
}

TEST(Watchdog, ReadsWatchdogSecAndFeedsThroughTheSocket) {
  FakeNotifySocket s;
  ASSERT_TRUE(s.ok());
  setenv("WATCHDOG_USEC", "300000", 1);
  setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  LoopHealth h;
  Watchdog w(h);
  ASSERT_TRUE(w.enabled());
  EXPECT_EQ(w.interval_ns(), 300'000'000);
  EXPECT_FALSE(w.poll(1'000));
  EXPECT_EQ(s.next(), "");
  h.beat();
  EXPECT_TRUE(w.poll(2'000));
  EXPECT_EQ(s.next(), "WATCHDOG=1");
  h.healthy = false;
  h.beat();
  EXPECT_FALSE(w.poll(400'000'000));
  EXPECT_EQ(s.next(), "");
  // Another process's watchdog variables are not ours.
  setenv("WATCHDOG_PID", "1", 1);
  Watchdog other(h);
  EXPECT_FALSE(other.enabled());
}

TEST(AllocGuardWithoutHooks, NothingIsCountedAndItSaysSo) {
  EXPECT_FALSE(alloc_hooks_installed());
  NoAllocScope scope;
  auto* p = new int(3);
  delete p;
  EXPECT_EQ(scope.allocations(), 0U);
}
