#include "delta/rt/alloc_guard.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdlib>

// Defined (= 1) by the hooks object library; a weak reference is null without it.
extern "C" {
__attribute__((weak)) extern const int delta_rt_alloc_hooks_present;
}

namespace delta::rt {

namespace {

struct ThreadState {
  std::uint64_t allocations;
  std::uint64_t frees;
  std::uint64_t bytes;
  std::uint64_t scoped_allocations;  // inside any scope of this thread
  std::uint64_t scoped_frees;
  std::uint32_t depth;                // open NoAllocScopes
  std::uint32_t abort_depth;          // of which Mode::Abort
};

// Initial-exec TLS: plain offset from the thread pointer, no __tls_get_addr (which
// could itself allocate) and no lazy initialisation: safe inside malloc.
constinit thread_local ThreadState tls __attribute__((tls_model("initial-exec"))) = {0, 0, 0, 0, 0, 0, 0};

std::atomic<std::uint64_t> g_violations{0};

[[noreturn]] void die(const char* what) noexcept {
  static const char head[] = "delta::rt::NoAllocScope: ";
  static const char tail[] = " inside a no-allocation scope; aborting\n";
  auto len = [](const char* s) {
    std::size_t n = 0;
    while (s[n] != '\0') ++n;
    return n;
  };
  ssize_t r = write(2, head, sizeof(head) - 1);
  r = write(2, what, len(what));
  r = write(2, tail, sizeof(tail) - 1);
  (void)r;
  std::abort();
}

}  // namespace

namespace detail {

void note_alloc(std::size_t bytes) noexcept {
  ThreadState& s = tls;
  ++s.allocations;
  s.bytes += bytes;
  if (s.depth != 0) {
    ++s.scoped_allocations;
    g_violations.fetch_add(1, std::memory_order_relaxed);
    if (s.abort_depth != 0) {
      s.abort_depth = 0;  // abort() itself may allocate: do not recurse
      die("heap allocation");
    }
  }
}

void note_free() noexcept {
  ThreadState& s = tls;
  ++s.frees;
  if (s.depth != 0) {
    ++s.scoped_frees;
    g_violations.fetch_add(1, std::memory_order_relaxed);
    if (s.abort_depth != 0) {
      s.abort_depth = 0;
      die("heap free");
    }
  }
}

}  // namespace detail

AllocCounters thread_alloc_counters() noexcept {
  return AllocCounters{tls.allocations, tls.frees, tls.bytes};
}

bool alloc_hooks_installed() noexcept { return &delta_rt_alloc_hooks_present != nullptr; }

std::uint64_t alloc_violations() noexcept { return g_violations.load(std::memory_order_relaxed); }

NoAllocScope::NoAllocScope(Mode mode) noexcept
    : alloc0_(tls.scoped_allocations), free0_(tls.scoped_frees), mode_(mode) {
  ++tls.depth;
  if (mode_ == Mode::Abort) ++tls.abort_depth;
}

NoAllocScope::~NoAllocScope() {
  --tls.depth;
  if (mode_ == Mode::Abort && tls.abort_depth > 0) --tls.abort_depth;
}

std::uint64_t NoAllocScope::allocations() const noexcept { return tls.scoped_allocations - alloc0_; }
std::uint64_t NoAllocScope::frees() const noexcept { return tls.scoped_frees - free0_; }

}  // namespace delta::rt
