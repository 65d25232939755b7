#include "delta/rt/setup.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <fmt/format.h>
#include <fmt/ranges.h>

namespace delta::rt {

namespace {

constexpr std::size_t kPage = 4096;

std::string errno_text(int e) { return fmt::format("{} ({})", std::strerror(e), e); }

int online_cpus() {
  const long n = sysconf(_SC_NPROCESSORS_CONF);
  return n > 0 ? static_cast<int>(n) : 1;
}

std::vector<int> current_affinity() {
  std::vector<int> out;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) != 0) return out;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) out.push_back(c);
  return out;
}

// Usable stack of the calling thread below the current frame [bytes], or 0 if unknown.
std::size_t stack_room() noexcept {
  pthread_attr_t attr;
  if (pthread_getattr_np(pthread_self(), &attr) != 0) return 0;
  void* base = nullptr;
  std::size_t size = 0;
  const int rc = pthread_attr_getstack(&attr, &base, &size);
  pthread_attr_destroy(&attr);
  if (rc != 0) return 0;
  // The frame address, not a local's: under AddressSanitizer's use-after-return
  // detection locals live on a heap-allocated fake stack, outside [base, base + size).
  const auto lo = reinterpret_cast<std::uintptr_t>(base);
  const auto cur = reinterpret_cast<std::uintptr_t>(__builtin_frame_address(0));
  return cur > lo && cur - lo <= size ? cur - lo : 0;
}

}  // namespace

std::string RtReport::describe() const {
  std::string s;
  s += fmt::format("scheduling: {}\n", fifo ? fmt::format("SCHED_FIFO priority {}", priority)
                                            : std::string("SCHED_OTHER (not real-time)"));
  s += fmt::format("memory locked: {}\n", memory_locked ? "yes (MCL_CURRENT|MCL_FUTURE)" : "no");
  s += fmt::format("malloc tuned: {}\n", malloc_tuned ? "yes (no trim, no mmap)" : "no");
  s += fmt::format("heap prefaulted: {} KiB\n", heap_prefaulted_kib);
  s += fmt::format("stack prefaulted: {} KiB\n", stack_prefaulted_kib);
  s += fmt::format("cpus: {}{}\n", fmt::join(cpus, ","), affinity_set ? " (set)" : " (inherited)");
  for (const auto& w : warnings) s += "warning: " + w + "\n";
  for (const auto& e : errors) s += "error: " + e + "\n";
  return s;
}

bool parse_cpu_list(std::string_view text, std::vector<int>& cpus, std::string& error) {
  cpus.clear();
  auto fail = [&](std::string_view why) {
    error = fmt::format("CPU list '{}': {}", text, why);
    cpus.clear();
    return false;
  };
  if (text.empty()) return fail("empty");
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string_view item = text.substr(pos, comma - pos);
    const std::size_t dash = item.find('-');
    int lo = 0;
    int hi = 0;
    auto num = [](std::string_view s, int& v) {
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
      return !s.empty() && r.ec == std::errc{} && r.ptr == s.data() + s.size() && v >= 0;
    };
    if (dash == std::string_view::npos) {
      if (!num(item, lo)) return fail(fmt::format("'{}' is not a CPU number", item));
      hi = lo;
    } else {
      if (!num(item.substr(0, dash), lo) || !num(item.substr(dash + 1), hi))
        return fail(fmt::format("'{}' is not a range a-b", item));
      if (hi < lo) return fail(fmt::format("range '{}' is reversed", item));
    }
    if (hi >= CPU_SETSIZE) return fail(fmt::format("CPU {} exceeds {}", hi, CPU_SETSIZE - 1));
    for (int c = lo; c <= hi; ++c) cpus.push_back(c);
    pos = comma + 1;
  }
  return true;
}

void validate(const RtConfig& cfg, RtReport& report) {
  if (cfg.priority != 0) {
    const int lo = sched_get_priority_min(SCHED_FIFO);
    const int hi = sched_get_priority_max(SCHED_FIFO);
    if (cfg.priority < lo || cfg.priority > hi)
      report.errors.push_back(
          fmt::format("priority {} outside SCHED_FIFO range {}..{} (0 = not real-time)",
                      cfg.priority, lo, hi));
  }
  const int n = online_cpus();
  for (int c : cfg.cpus)
    if (c < 0 || c >= n)
      report.errors.push_back(fmt::format("CPU {} does not exist (this machine has 0..{})", c, n - 1));
  if (cfg.stack_prefault_kib > 64 * 1024)
    report.errors.push_back(fmt::format("stack prefault {} KiB is more than 64 MiB", cfg.stack_prefault_kib));
}

void apply_process_setup(const RtConfig& cfg, RtReport& report) {
  if (cfg.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      report.memory_locked = true;
    } else {
      const int e = errno;
      rlimit rl{};
      getrlimit(RLIMIT_MEMLOCK, &rl);
      std::string msg = fmt::format(
          "mlockall(MCL_CURRENT|MCL_FUTURE) failed: {}; RLIMIT_MEMLOCK is {} — grant "
          "CAP_IPC_LOCK or LimitMEMLOCK=infinity; page faults may add latency",
          errno_text(e),
          rl.rlim_cur == RLIM_INFINITY ? std::string("unlimited") : fmt::format("{} bytes", rl.rlim_cur));
      (cfg.require_lock ? report.errors : report.warnings).push_back(std::move(msg));
    }
  }
  if (cfg.tune_malloc) {
    // -1: never give freed memory back (trim); 0: no mmap'd chunks, every block comes
    // from the (locked, prefaulted) arena.
    const bool trim = mallopt(M_TRIM_THRESHOLD, -1) == 1;
    const bool mmap = mallopt(M_MMAP_MAX, 0) == 1;
    report.malloc_tuned = trim && mmap;
    if (!report.malloc_tuned) report.warnings.push_back("mallopt(M_TRIM_THRESHOLD/M_MMAP_MAX) refused");
  }
  if (cfg.heap_prefault_kib > 0) {
    const std::size_t bytes = cfg.heap_prefault_kib * 1024;
    auto* p = static_cast<volatile unsigned char*>(std::malloc(bytes));
    if (p == nullptr) {
      report.errors.push_back(fmt::format("heap prefault: cannot allocate {} KiB", cfg.heap_prefault_kib));
    } else {
      for (std::size_t i = 0; i < bytes; i += kPage) p[i] = 1;
      std::free(const_cast<unsigned char*>(p));
      report.heap_prefaulted_kib = cfg.heap_prefault_kib;
      if (!report.malloc_tuned)
        report.warnings.push_back("heap prefault without malloc tuning: the pages may be returned");
    }
  }
}

__attribute__((noinline)) std::size_t prefault_stack(std::size_t kib) noexcept {
  const std::size_t bytes = kib * 1024;
  const std::size_t room = stack_room();
  // Keep 64 KiB of the thread's stack for the frames below this one and the guard.
  if (bytes == 0 || room < bytes + 64 * 1024) return 0;
  auto* p = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += kPage) p[i] = 0;
  p[bytes - 1] = 0;
  return kib;
}

bool make_thread_non_realtime() noexcept {
  sched_param sp{};
  sp.sched_priority = 0;
  return pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp) == 0;
}

void apply_thread_setup(const RtConfig& cfg, RtReport& report) {
  validate(cfg, report);
  if (!report.errors.empty()) return;

  if (!cfg.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cfg.cpus) CPU_SET(c, &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (rc == 0) {
      report.affinity_set = true;
    } else {
      report.errors.push_back(fmt::format("CPU affinity {} refused: {}", fmt::join(cfg.cpus, ","), errno_text(rc)));
    }
  }
  report.cpus = current_affinity();

  if (cfg.priority > 0) {
    sched_param sp{};
    sp.sched_priority = cfg.priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      report.fifo = true;
      report.priority = cfg.priority;
    } else {
      rlimit rl{};
      getrlimit(RLIMIT_RTPRIO, &rl);
      std::string msg = fmt::format(
          "SCHED_FIFO priority {} not granted: {}; RLIMIT_RTPRIO is {} — run with "
          "CAP_SYS_NICE or LimitRTPRIO={}; running SCHED_OTHER, latencies are not bounded",
          cfg.priority, errno_text(rc),
          rl.rlim_cur == RLIM_INFINITY ? std::string("unlimited") : std::to_string(rl.rlim_cur),
          cfg.priority);
      (cfg.require_fifo ? report.errors : report.warnings).push_back(std::move(msg));
    }
  }
  if (!report.fifo) {
    int policy = 0;
    sched_param sp{};
    if (pthread_getschedparam(pthread_self(), &policy, &sp) == 0 && policy == SCHED_FIFO) {
      report.fifo = true;  // inherited, e.g. CPUSchedulingPolicy=fifo in the unit
      report.priority = sp.sched_priority;
    }
  }

  if (cfg.stack_prefault_kib > 0) {
    report.stack_prefaulted_kib = prefault_stack(cfg.stack_prefault_kib);
    if (report.stack_prefaulted_kib == 0)
      report.warnings.push_back(fmt::format(
          "stack prefault of {} KiB does not fit this thread's stack; not done", cfg.stack_prefault_kib));
  }
}

}  // namespace delta::rt
