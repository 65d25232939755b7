#pragma once
// Allocation guard: counts heap operations per thread and flags any inside a
// NoAllocScope.
//
// The counting needs the allocation hooks, the object library `delta_rt_alloc_hooks`:
// link it into an executable to replace the global operator new / delete (all forms)
// and malloc, calloc, realloc, free, memalign, aligned_alloc, posix_memalign, valloc and
// pvalloc (forwarded to glibc's __libc_* entry points). Without it nothing is counted
// and alloc_hooks_installed() is false, so a test can insist on it.
//
// Counting costs a few thread-local increments per allocation; no locks, no system
// calls. An allocation inside a NoAllocScope in Mode::Abort writes one line to stderr
// and aborts (for tests); in Mode::Count it is counted (per scope and process-wide).
#include <cstddef>
#include <cstdint>

namespace delta::rt {

/// Heap operations of the calling thread since it started.
struct AllocCounters {
  std::uint64_t allocations = 0;  ///< malloc-like calls (new, malloc, calloc, realloc, ...)
  std::uint64_t frees = 0;        ///< free / delete of a non-null pointer
  std::uint64_t bytes = 0;        ///< bytes requested by the allocations
};

AllocCounters thread_alloc_counters() noexcept;

/// True if the allocation hooks are linked into this program.
bool alloc_hooks_installed() noexcept;

/// Heap operations (allocations and frees) made inside any NoAllocScope on any thread
/// since the program started. Readable from any thread.
std::uint64_t alloc_violations() noexcept;

class NoAllocScope {
 public:
  enum class Mode : std::uint8_t { Count, Abort };
  explicit NoAllocScope(Mode mode = Mode::Count) noexcept;
  ~NoAllocScope();
  NoAllocScope(const NoAllocScope&) = delete;
  NoAllocScope& operator=(const NoAllocScope&) = delete;

  /// Allocations on this thread since the scope opened (nested scopes included).
  std::uint64_t allocations() const noexcept;
  /// Frees on this thread since the scope opened.
  std::uint64_t frees() const noexcept;

 private:
  std::uint64_t alloc0_;
  std::uint64_t free0_;
  Mode mode_;
};

namespace detail {
// Called by the hooks (alloc_hooks.cpp) on every heap operation.
void note_alloc(std::size_t bytes) noexcept;
void note_free() noexcept;
}  // namespace detail

}  // namespace delta::rt
