#pragma once
// Real-time set-up, done once before the loop starts (not real-time itself: it may
// allocate and it logs nothing — it returns a report the caller logs).
//
// Process-wide: mlockall(MCL_CURRENT | MCL_FUTURE), malloc tuned so that freed memory is
// never returned to the kernel (M_TRIM_THRESHOLD) and large blocks do not use mmap
// (M_MMAP_MAX = 0), and a heap prefault (allocate, touch and free N KiB so the arena
// already holds the pages). Per thread (call it on the real-time thread itself):
// SCHED_FIFO with the configured priority, CPU affinity from a list, and a stack
// prefault (touch N KiB below the current frame so no page fault happens later).
//
// Anything not granted (e.g. SCHED_FIFO without CAP_SYS_NICE / RLIMIT_RTPRIO in CI) is
// a warning in the report, unless the config says it is required, then an error.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace delta::rt {

struct RtConfig {
  int priority = 80;              ///< SCHED_FIFO priority 1..99; 0 = keep SCHED_OTHER
  bool require_fifo = false;      ///< true: not getting SCHED_FIFO is an error
  std::vector<int> cpus;          ///< CPU affinity of the real-time thread; empty = any
  bool lock_memory = true;        ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  bool require_lock = false;      ///< true: failing mlockall is an error
  std::size_t stack_prefault_kib = 256;  ///< stack to touch on the real-time thread [KiB]
  std::size_t heap_prefault_kib = 4096;  ///< heap to allocate, touch and keep [KiB]
  bool tune_malloc = true;        ///< M_TRIM_THRESHOLD = -1 and M_MMAP_MAX = 0
};

/// What was asked for and what was granted.
struct RtReport {
  // Process-wide.
  bool memory_locked = false;
  bool malloc_tuned = false;
  std::size_t heap_prefaulted_kib = 0;
  // Thread.
  bool fifo = false;              ///< the thread runs SCHED_FIFO
  int priority = 0;               ///< its priority (0 for SCHED_OTHER)
  std::vector<int> cpus;          ///< CPUs it may run on after set-up
  bool affinity_set = false;
  std::size_t stack_prefaulted_kib = 0;

  std::vector<std::string> warnings;  ///< not granted, running anyway
  std::vector<std::string> errors;    ///< not granted and required, or invalid config
  bool ok() const { return errors.empty(); }
  /// One line per fact, for the log.
  std::string describe() const;
};

/// Parses a CPU list such as "1", "0,2" or "0-1,3". Returns false (and a message in
/// `error`) on a malformed list.
bool parse_cpu_list(std::string_view text, std::vector<int>& cpus, std::string& error);

/// Checks a config without applying it: priority range, CPUs that exist, sizes.
/// Appends to report.errors.
void validate(const RtConfig& cfg, RtReport& report);

/// mlockall, malloc tuning, heap prefault. Call once, early, from any thread.
void apply_process_setup(const RtConfig& cfg, RtReport& report);

/// SCHED_FIFO, affinity and stack prefault for the calling thread.
void apply_thread_setup(const RtConfig& cfg, RtReport& report);

/// Puts the calling thread back to SCHED_OTHER (always permitted). For helper threads
/// (log drain, watchdog, status) of a process started under SCHED_FIFO by systemd.
/// Returns false if the kernel refused.
bool make_thread_non_realtime() noexcept;

/// Touches `kib` KiB of stack below the caller's frame (one write per page).
/// Returns the number of KiB touched (0 if it does not fit the thread's stack).
std::size_t prefault_stack(std::size_t kib) noexcept;

}  // namespace delta::rt
