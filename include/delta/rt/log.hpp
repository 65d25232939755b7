#pragma once
// Logging off the real-time thread. The real-time thread pushes small POD records
// (level, code, a static format string, up to four numbers) into a lock-free SPSC
// queue: it never blocks, never allocates, never formats; a full queue counts a drop.
// A non-real-time LogDrain thread pops them, formats them with fmt ('{}' placeholders)
// and writes them to spdlog: to the systemd journal when the process runs under systemd
// (its stderr is the journal stream, JOURNAL_STREAM) and to stderr otherwise.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <type_traits>

#include "delta/rt/spsc_queue.hpp"
#include "delta/rt/time.hpp"

namespace spdlog {
class logger;
}

namespace delta::rt {

enum class LogLevel : std::uint8_t { Trace, Debug, Info, Warn, Error, Critical };

/// One argument of a record: a signed or unsigned integer or a double.
struct LogArg {
  enum class Kind : std::uint8_t { None, Int, Uint, Double };
  Kind kind = Kind::None;
  union {
    std::int64_t i;
    std::uint64_t u;
    double d;
  };
  LogArg() noexcept : i(0) {}
};

/// A log record. `fmt` must point to a string with static storage duration (a literal):
/// only the pointer crosses the queue.
struct LogRecord {
  std::int64_t t_ns = 0;          ///< CLOCK_MONOTONIC time of the event [ns]
  const char* fmt = nullptr;      ///< static format string with '{}' placeholders
  LogArg args[4];
  std::uint16_t code = 0;         ///< event code (0 = none), shown as [code N]
  LogLevel level = LogLevel::Info;
  std::uint8_t nargs = 0;
};
static_assert(std::is_trivially_copyable_v<LogRecord>);

inline constexpr std::size_t kLogQueueCapacity = 1024;
using LogQueue = SpscQueue<LogRecord, kLogQueueCapacity>;

namespace detail {
template <typename A>
LogArg to_arg(A a) noexcept {
  LogArg r;
  if constexpr (std::is_floating_point_v<A>) {
    r.kind = LogArg::Kind::Double;
    r.d = static_cast<double>(a);
  } else if constexpr (std::is_signed_v<A>) {
    r.kind = LogArg::Kind::Int;
    r.i = static_cast<std::int64_t>(a);
  } else {
    static_assert(std::is_unsigned_v<A> || std::is_enum_v<A>, "numbers only");
    r.kind = LogArg::Kind::Uint;
    r.u = static_cast<std::uint64_t>(a);
  }
  return r;
}
}  // namespace detail

/// Real-time side: push a record (never blocks). Returns false if it was dropped.
template <std::size_t N, typename... A>
bool rt_log(LogQueue& q, LogLevel level, std::uint16_t code, const char (&fmt)[N], A... args) noexcept {
  static_assert(sizeof...(A) <= 4, "at most four arguments");
  LogRecord r;
  r.t_ns = now_ns();
  r.fmt = fmt;
  r.code = code;
  r.level = level;
  r.nargs = static_cast<std::uint8_t>(sizeof...(A));
  std::size_t i = 0;
  ((r.args[i++] = detail::to_arg(args)), ...);
  return q.push(r);
}

/// The text of a record (non-real-time: allocates). A malformed format string gives
/// the raw format and the arguments instead of throwing.
std::string format_record(const LogRecord& r);

/// True if `fd` is the stream systemd connected to the journal (JOURNAL_STREAM holds
/// "device:inode" of it), i.e. the process is run by systemd with output to the journal.
bool is_journal_stream(int fd);

/// A logger for `name`: journal (sd_journal_send, with priority) if stderr is the
/// journal stream, otherwise colour stderr. Registered with spdlog.
std::shared_ptr<spdlog::logger> make_logger(const char* name);

/// Drains a LogQueue into a logger on its own (non-real-time) thread, polling every
/// `poll_ms` milliseconds; drops are reported once per change of the drop count.
class LogDrain {
 public:
  LogDrain(LogQueue& q, std::shared_ptr<spdlog::logger> logger, int poll_ms = 5);
  ~LogDrain();  ///< stops and drains what is left
  LogDrain(const LogDrain&) = delete;
  LogDrain& operator=(const LogDrain&) = delete;

  void start();
  void stop();
  /// Pops and writes everything queued now (the thread calls this; tests may too).
  std::size_t drain_once();
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_relaxed); }

 private:
  LogQueue& q_;
  std::shared_ptr<spdlog::logger> logger_;
  int poll_ms_;
  std::int64_t mono_to_real_ns_;  ///< CLOCK_REALTIME - CLOCK_MONOTONIC at construction
  std::atomic<bool> run_{false};
  std::atomic<std::uint64_t> written_{0};
  std::uint64_t reported_drops_ = 0;
  std::thread thread_;
};

}  // namespace delta::rt
