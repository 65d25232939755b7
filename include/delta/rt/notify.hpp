#pragma once
// systemd integration: sd_notify messages (READY=1, STATUS=..., WATCHDOG=1,
// STOPPING=1) and the service watchdog (WatchdogSec=, seen through WATCHDOG_USEC and
// sd_watchdog_enabled). Outside systemd (no NOTIFY_SOCKET) every call is a no-op that
// returns false. Not for the real-time thread: sd_notify is a socket send.
//
// The watchdog is fed from the loop's health, not from a timer: the real-time thread
// bumps a LoopHealth heartbeat every cycle and clears `healthy` on a fault; a non-RT
// thread calls Watchdog::poll() often, which sends WATCHDOG=1 (at most every half
// watchdog interval) only if the heartbeat advanced since the last feed and the loop
// says it is healthy. A stalled or faulted loop therefore lets systemd restart it.
#include <atomic>
#include <cstdint>
#include <string_view>

namespace delta::rt {

/// Shared between the real-time thread (writer) and the watchdog (reader).
struct LoopHealth {
  std::atomic<std::uint64_t> heartbeat{0};  ///< incremented once per completed cycle
  std::atomic<bool> healthy{true};          ///< false: fault, stop feeding the watchdog
  void beat() noexcept { heartbeat.fetch_add(1, std::memory_order_release); }
};

class Notifier {
 public:
  /// True if NOTIFY_SOCKET is set (the process runs as a Type=notify service).
  static bool available() noexcept;
  bool ready() const noexcept;                       ///< READY=1
  bool status(std::string_view text) const noexcept; ///< STATUS=text (one line)
  bool ready_with_status(std::string_view text) const noexcept;
  bool watchdog() const noexcept;                    ///< WATCHDOG=1
  bool stopping() const noexcept;                    ///< STOPPING=1
  bool send(std::string_view message) const noexcept;  ///< raw "KEY=VALUE\n..." message
};

/// The decision of when to feed, without I/O (tested on its own).
class WatchdogGate {
 public:
  /// interval_ns: the service's watchdog interval (WatchdogSec); feeds at half of it.
  explicit WatchdogGate(std::int64_t interval_ns) noexcept : interval_(interval_ns) {}
  /// True if WATCHDOG=1 should be sent now: healthy, the heartbeat advanced since the
  /// last feed (for the first feed: since 0, i.e. the loop has run), and at least half
  /// an interval since the last feed.
  bool should_feed(std::int64_t now_ns, std::uint64_t heartbeat, bool healthy) noexcept;
  std::int64_t interval_ns() const noexcept { return interval_; }

 private:
  std::int64_t interval_;
  std::int64_t last_feed_ = 0;
  std::uint64_t last_beat_ = 0;
  bool fed_ = false;
};

class Watchdog {
 public:
  /// Reads the watchdog interval with sd_watchdog_enabled(); enabled() is false
  /// outside systemd or without WatchdogSec=.
  explicit Watchdog(const LoopHealth& health) noexcept;
  bool enabled() const noexcept { return interval_ns_ > 0; }
  std::int64_t interval_ns() const noexcept { return interval_ns_; }
  /// Call often (e.g. every 10 ms) from a non-RT thread; returns true if it fed.
  bool poll(std::int64_t now_ns) noexcept;

 private:
  const LoopHealth& health_;
  std::int64_t interval_ns_ = 0;
  WatchdogGate gate_;
  Notifier notifier_;
};

}  // namespace delta::rt
