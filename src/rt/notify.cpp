#include "delta/rt/notify.hpp"

#include <systemd/sd-daemon.h>

#include <cstdint>
#include <cstdlib>
#include <string>

namespace delta::rt {

bool Notifier::available() noexcept { return std::getenv("NOTIFY_SOCKET") != nullptr; }

bool Notifier::send(std::string_view message) const noexcept {
  if (!available()) return false;
  try {
    const std::string m(message);
    return sd_notify(0, m.c_str()) > 0;
  } catch (...) {
    return false;
  }
}

bool Notifier::ready() const noexcept { return send("READY=1"); }
bool Notifier::watchdog() const noexcept { return send("WATCHDOG=1"); }
bool Notifier::stopping() const noexcept { return send("STOPPING=1"); }

namespace {
std::string one_line(std::string_view text) {
  std::string s(text);
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}
}  // namespace

bool Notifier::status(std::string_view text) const noexcept {
  try {
    return send("STATUS=" + one_line(text));
  } catch (...) {
    return false;
  }
}

bool Notifier::ready_with_status(std::string_view text) const noexcept {
  try {
    return send("READY=1\nSTATUS=" + one_line(text));
  } catch (...) {
    return false;
  }
}

bool WatchdogGate::should_feed(std::int64_t now_ns, std::uint64_t heartbeat, bool healthy) noexcept {
  if (!healthy || interval_ <= 0) return false;
  if (heartbeat == last_beat_) return false;  // no cycle since the last feed (or not started)
  if (fed_ && now_ns - last_feed_ < interval_ / 2) return false;  // not yet time
  fed_ = true;
  last_feed_ = now_ns;
  last_beat_ = heartbeat;
  return true;
}

Watchdog::Watchdog(const LoopHealth& health) noexcept : health_(health), gate_(0) {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0) interval_ns_ = static_cast<std::int64_t>(usec) * 1000;
  gate_ = WatchdogGate(interval_ns_);
}

bool Watchdog::poll(std::int64_t now_ns) noexcept {
  if (!enabled()) return false;
  const std::uint64_t beat = health_.heartbeat.load(std::memory_order_acquire);
  const bool ok = health_.healthy.load(std::memory_order_acquire);
  if (!gate_.should_feed(now_ns, beat, ok)) return false;
  return notifier_.watchdog();
}

}  // namespace delta::rt
