#pragma once
// Syscall guard, for tests: proves that a piece of code (a control cycle) makes no
// system call outside an allow-list. A seccomp-bpf filter installed on one thread lets
// the allowed system calls through and TRAPS every other one: the kernel skips the call
// and raises SIGSYS, whose handler records the system call number (in thread-local
// storage, async-signal-safe) and makes the call return -ENOSYS.
//
// A seccomp filter cannot be removed from a thread, so run_guarded() runs the code on a
// fresh thread that ends afterwards. Besides the allow-list the filter always allows
// rt_sigreturn (to return from the SIGSYS handler) and exit (to end the thread); the
// thread's own teardown calls are trapped but not recorded. Linux x86-64 only.
#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>

namespace delta::rt {

/// The system calls of CAN I/O over SocketCAN (classic and FD) and of the periodic
/// clock: read, write, sendto, recvfrom, sendmsg, recvmsg, sendmmsg, recvmmsg, poll,
/// ppoll, clock_nanosleep.
std::span<const int> can_io_syscalls() noexcept;

struct GuardedRun {
  bool installed = false;          ///< the filter was installed and the code ran
  std::string error;               ///< why not, if !installed
  std::uint64_t trapped = 0;       ///< system calls outside the allow-list while armed
  std::array<long, 64> numbers{};  ///< the first of them (system call numbers), in order
  std::uint64_t allocations = 0;   ///< heap operations in the code (needs the alloc hooks)
  std::size_t recorded() const { return trapped < numbers.size() ? trapped : numbers.size(); }
  bool contains(long nr) const;
  /// "getpid(39), mmap(9)" style list of the recorded calls.
  std::string describe() const;
};

namespace detail {
GuardedRun run_guarded_impl(std::span<const int> allowed, void (*fn)(void*), void* ctx);
}

/// Runs fn() on a new thread under the seccomp filter (allowed + rt_sigreturn + exit)
/// and inside a NoAllocScope (Mode::Count), and reports what it trapped and allocated.
template <typename F>
GuardedRun run_guarded(std::span<const int> allowed, F&& fn) {
  auto tramp = [](void* p) { (*static_cast<std::remove_reference_t<F>*>(p))(); };
  return detail::run_guarded_impl(allowed, tramp, static_cast<void*>(&fn));
}

/// Name of an x86-64 system call number for messages ("?" if not in the short table).
const char* syscall_name(long nr) noexcept;

}  // namespace delta::rt
