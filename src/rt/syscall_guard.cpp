#include "delta/rt/syscall_guard.hpp"

#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <ucontext.h>

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "delta/rt/alloc_guard.hpp"

namespace delta::rt {

namespace {

constexpr int kCanIo[] = {
    SYS_read,    SYS_write,    SYS_sendto,   SYS_recvfrom, SYS_sendmsg, SYS_recvmsg,
    SYS_sendmmsg, SYS_recvmmsg, SYS_poll,     SYS_ppoll,    SYS_clock_nanosleep,
};

struct TrapLog {
  std::uint64_t count;
  long numbers[64];
  bool armed;
};
constinit thread_local TrapLog t_trap __attribute__((tls_model("initial-exec"))) = {0, {}, false};

void on_sigsys(int, siginfo_t* info, void* uctx) {
  TrapLog& t = t_trap;
  if (t.armed) {
    if (t.count < 64) t.numbers[t.count] = info->si_syscall;
    ++t.count;
  }
  auto* uc = static_cast<ucontext_t*>(uctx);
  uc->uc_mcontext.gregs[REG_RAX] = -ENOSYS;  // the skipped call "fails"
}

std::once_flag g_handler_once;
bool g_handler_ok = false;

void install_handler() {
  struct sigaction sa {};
  sa.sa_sigaction = on_sigsys;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  g_handler_ok = sigaction(SIGSYS, &sa, nullptr) == 0;
}

// Builds: arch check, always-allowed calls, allow-list, else TRAP.
std::vector<sock_filter> build_filter(std::span<const int> allowed) {
  std::vector<int> nrs(allowed.begin(), allowed.end());
  nrs.push_back(SYS_rt_sigreturn);
  nrs.push_back(SYS_exit);
  std::vector<sock_filter> f;
  f.push_back(BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, arch)));
  f.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, AUDIT_ARCH_X86_64, 1, 0));
  f.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS));
  f.push_back(BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, nr)));
  const std::size_t n = nrs.size();
  for (std::size_t i = 0; i < n; ++i) {
    // True: jump over the remaining comparisons and the TRAP, to ALLOW.
    f.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, static_cast<std::uint32_t>(nrs[i]),
                         static_cast<std::uint8_t>(n - i), 0));
  }
  f.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_TRAP));
  f.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW));
  return f;
}

}  // namespace

std::span<const int> can_io_syscalls() noexcept { return kCanIo; }

bool GuardedRun::contains(long nr) const {
  for (std::size_t i = 0; i < recorded(); ++i)
    if (numbers[i] == nr) return true;
  return false;
}

std::string GuardedRun::describe() const {
  std::string s;
  for (std::size_t i = 0; i < recorded(); ++i) {
    if (!s.empty()) s += ", ";
    s += fmt::format("{}({})", syscall_name(numbers[i]), numbers[i]);
  }
  if (trapped > recorded()) s += fmt::format(", ... ({} in all)", trapped);
  return s;
}

namespace detail {

GuardedRun run_guarded_impl(std::span<const int> allowed, void (*fn)(void*), void* ctx) {
  GuardedRun result;
  if (allowed.size() > 200) {
    result.error = "allow-list longer than 200 entries";
    return result;
  }
  std::call_once(g_handler_once, install_handler);
  if (!g_handler_ok) {
    result.error = fmt::format("sigaction(SIGSYS): {}", std::strerror(errno));
    return result;
  }
  const std::vector<sock_filter> filter = build_filter(allowed);
  sock_fprog prog{};
  prog.len = static_cast<unsigned short>(filter.size());
  prog.filter = const_cast<sock_filter*>(filter.data());

  int install_errno = 0;
  // Everything the thread needs is prepared here: after the filter only fn runs.
  std::thread th([&] {
    if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0 ||
        prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, &prog, 0, 0) != 0) {
      install_errno = errno;
      return;
    }
    TrapLog& t = t_trap;
    t.count = 0;
    {
      NoAllocScope scope(NoAllocScope::Mode::Count);
      t.armed = true;
      fn(ctx);
      t.armed = false;
      result.allocations = scope.allocations() + scope.frees();
    }
    result.trapped = t.count;
    for (std::size_t i = 0; i < result.numbers.size() && i < t.count; ++i) result.numbers[i] = t.numbers[i];
    result.installed = true;
  });
  th.join();
  if (!result.installed)
    result.error = fmt::format("seccomp filter not installed: {}", std::strerror(install_errno));
  return result;
}

}  // namespace detail

const char* syscall_name(long nr) noexcept {
  switch (nr) {
    case SYS_read: return "read";
    case SYS_write: return "write";
    case SYS_open: return "open";
    case SYS_close: return "close";
    case SYS_poll: return "poll";
    case SYS_mmap: return "mmap";
    case SYS_munmap: return "munmap";
    case SYS_brk: return "brk";
    case SYS_rt_sigprocmask: return "rt_sigprocmask";
    case SYS_ioctl: return "ioctl";
    case SYS_madvise: return "madvise";
    case SYS_getpid: return "getpid";
    case SYS_sendto: return "sendto";
    case SYS_recvfrom: return "recvfrom";
    case SYS_sendmsg: return "sendmsg";
    case SYS_recvmsg: return "recvmsg";
    case SYS_futex: return "futex";
    case SYS_clock_gettime: return "clock_gettime";
    case SYS_clock_nanosleep: return "clock_nanosleep";
    case SYS_nanosleep: return "nanosleep";
    case SYS_openat: return "openat";
    case SYS_ppoll: return "ppoll";
    case SYS_gettid: return "gettid";
    case SYS_sched_yield: return "sched_yield";
    case SYS_mprotect: return "mprotect";
    case SYS_getrandom: return "getrandom";
    default: return "?";
  }
}

}  // namespace delta::rt
