#include <gtest/gtest.h>
#include <linux/capability.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <fstream>
#include <string>
#include <thread>

#include "delta/rt/setup.hpp"

using namespace delta::rt;

TEST(CpuList, ParsesListsAndRanges) {
  std::vector<int> c;
  std::string err;
  ASSERT_TRUE(parse_cpu_list("1", c, err));
  EXPECT_EQ(c, (std::vector<int>{1}));
  ASSERT_TRUE(parse_cpu_list("0-2,5", c, err));
  EXPECT_EQ(c, (std::vector<int>{0, 1, 2, 5}));
  for (const char* bad : {"", "a", "1,", "3-1", "-1", "1-", "2,,3", "9999"}) {
    EXPECT_FALSE(parse_cpu_list(bad, c, err)) << bad;
    EXPECT_NE(err.find("CPU list"), std::string::npos) << bad;
    EXPECT_TRUE(c.empty());
  }
}

TEST(RtSetup, ValidateNamesWhatIsWrong) {
  RtConfig cfg;
  cfg.priority = 120;
  cfg.cpus = {0, 4096 - 1};
  RtReport r;
  validate(cfg, r);
  ASSERT_EQ(r.errors.size(), 2U);
  EXPECT_NE(r.errors[0].find("priority 120 outside SCHED_FIFO range 1..99"), std::string::npos);
  EXPECT_NE(r.errors[1].find("CPU 4095 does not exist"), std::string::npos);
  EXPECT_FALSE(r.ok());
}

namespace {
int thread_policy() {
  int policy = -1;
  sched_param sp{};
  pthread_getschedparam(pthread_self(), &policy, &sp);
  return policy;
}

// Drops CAP_SYS_NICE from the calling thread only (capabilities are per thread).
void drop_sys_nice_on_this_thread() {
  __user_cap_header_struct hdr{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2]{};
  ASSERT_EQ(syscall(SYS_capget, &hdr, data), 0);
  data[0].effective &= ~(1U << CAP_SYS_NICE);
  data[0].permitted &= ~(1U << CAP_SYS_NICE);
  ASSERT_EQ(syscall(SYS_capset, &hdr, data), 0);
}
}  // namespace

TEST(RtSetup, ThreadGetsFifoAndAffinityOrSaysWhyNot) {
  RtReport r;
  int policy = -1;
  std::thread th([&] {
    RtConfig cfg;
    cfg.priority = 10;
    cfg.cpus = {0};
    cfg.stack_prefault_kib = 64;
    apply_thread_setup(cfg, r);
    policy = thread_policy();
  });
  th.join();
  EXPECT_TRUE(r.ok()) << r.describe();
  EXPECT_EQ(r.cpus, (std::vector<int>{0}));
  EXPECT_TRUE(r.affinity_set);
  EXPECT_EQ(r.stack_prefaulted_kib, 64U);
  // The report matches what the kernel says.
  EXPECT_EQ(r.fifo, policy == SCHED_FIFO);
  if (r.fifo) {
    EXPECT_EQ(r.priority, 10);
  } else {
    ASSERT_EQ(r.warnings.size(), 1U);
    EXPECT_NE(r.warnings[0].find("not granted"), std::string::npos);
  }
}

TEST(RtSetup, FifoRefusedIsAWarningOrAnErrorWhenRequired) {
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_RTPRIO, &old), 0);
  rlimit none = old;
  none.rlim_cur = 0;
  ASSERT_EQ(setrlimit(RLIMIT_RTPRIO, &none), 0);
  RtReport soft, hard;
  int policy = -1;
  std::thread th([&] {
    drop_sys_nice_on_this_thread();
    RtConfig cfg;
    cfg.priority = 50;
    cfg.stack_prefault_kib = 0;
    apply_thread_setup(cfg, soft);
    cfg.require_fifo = true;
    apply_thread_setup(cfg, hard);
    policy = thread_policy();
  });
  th.join();
  setrlimit(RLIMIT_RTPRIO, &old);
  EXPECT_NE(policy, SCHED_FIFO);
  EXPECT_FALSE(soft.fifo);
  EXPECT_TRUE(soft.ok());
  ASSERT_EQ(soft.warnings.size(), 1U);
  EXPECT_NE(soft.warnings[0].find("SCHED_FIFO priority 50 not granted"), std::string::npos);
  EXPECT_NE(soft.warnings[0].find("LimitRTPRIO=50"), std::string::npos);
  EXPECT_FALSE(hard.ok());
  ASSERT_EQ(hard.errors.size(), 1U);
  EXPECT_NE(hard.describe().find("error: SCHED_FIFO"), std::string::npos);
}

namespace {
long thread_minor_faults() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  return u.ru_minflt;
}
__attribute__((noinline)) int use_stack(std::size_t bytes) {
  auto* p = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 512) p[i] = static_cast<unsigned char>(i);
  return p[0];
}
}  // namespace

TEST(RtSetup, StackPrefaultRemovesLaterPageFaults) {
  long faults_cold = -1, faults_warm = -1;
  std::size_t done = 0;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, 2 * 1024 * 1024);
  struct Ctx {
    long* cold;
    long* warm;
    std::size_t* done;
  } ctx{&faults_cold, &faults_warm, &done};
  pthread_t t;
  ASSERT_EQ(pthread_create(
                &t, &attr,
                [](void* a) -> void* {
                  auto* c = static_cast<Ctx*>(a);
                  // Fresh stack: using 512 KiB of it faults pages in.
                  long f0 = thread_minor_faults();
                  use_stack(512 * 1024);
                  *c->cold = thread_minor_faults() - f0;
                  // After a prefault of 1 MiB, using 768 KiB faults nothing.
                  *c->done = prefault_stack(1024);
                  f0 = thread_minor_faults();
                  use_stack(768 * 1024);
                  *c->warm = thread_minor_faults() - f0;
                  return nullptr;
                },
                &ctx),
            0);
  pthread_join(t, nullptr);
  pthread_attr_destroy(&attr);
  EXPECT_EQ(done, 1024U);
  EXPECT_GT(faults_cold, 64);  // 128 pages touched for the first time
  EXPECT_EQ(faults_warm, 0);
  EXPECT_EQ(prefault_stack(64 * 1024), 0U);  // does not fit: refused, not crashed
}

namespace {
long vm_locked_kib() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmLck:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}
}  // namespace

TEST(RtSetup, ProcessSetupLocksMemoryAndPrefaultsHeap) {
  RtConfig cfg;
  cfg.heap_prefault_kib = 1024;
  RtReport r;
  apply_process_setup(cfg, r);
  EXPECT_TRUE(r.ok()) << r.describe();
  EXPECT_EQ(r.memory_locked, vm_locked_kib() > 0);
  if (!r.memory_locked) {
    ASSERT_FALSE(r.warnings.empty());
    EXPECT_NE(r.warnings[0].find("mlockall"), std::string::npos);
  }
  EXPECT_TRUE(r.malloc_tuned);
  EXPECT_EQ(r.heap_prefaulted_kib, 1024U);
  EXPECT_NE(r.describe().find("heap prefaulted: 1024 KiB"), std::string::npos);
  munlockall();
}

TEST(RtSetup, HelperThreadsCanLeaveFifo) {
  int before = -1, after = -1;
  std::thread th([&] {
    sched_param sp{};
    sp.sched_priority = 5;
    pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);  // may be refused in CI
    before = thread_policy();
    EXPECT_TRUE(make_thread_non_realtime());
    after = thread_policy();
  });
  th.join();
  EXPECT_EQ(after, SCHED_OTHER) << "was " << before;
}
