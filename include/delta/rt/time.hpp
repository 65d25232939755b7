#pragma once
// Monotonic time in integer nanoseconds. clock_gettime(CLOCK_MONOTONIC) is served by
// the vDSO on x86-64 Linux: no system call, no allocation, safe in the real-time cycle.
#include <time.h>

#include <cstdint>

namespace delta::rt {

/// Nanoseconds on CLOCK_MONOTONIC (arbitrary origin, never jumps).
inline std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

inline timespec to_timespec(std::int64_t t_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000LL);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000LL);
  return ts;
}

}  // namespace delta::rt
