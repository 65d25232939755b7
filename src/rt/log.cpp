#include "delta/rt/log.hpp"

#include "delta/rt/setup.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fmt/args.h>
#include <fmt/format.h>

namespace delta::rt {

namespace {

spdlog::level::level_enum to_spdlog(LogLevel l) {
  switch (l) {
    case LogLevel::Trace: return spdlog::level::trace;
    case LogLevel::Debug: return spdlog::level::debug;
    case LogLevel::Info: return spdlog::level::info;
    case LogLevel::Warn: return spdlog::level::warn;
    case LogLevel::Error: return spdlog::level::err;
    case LogLevel::Critical: return spdlog::level::critical;
  }
  return spdlog::level::info;
}

void push_arg(fmt::dynamic_format_arg_store<fmt::format_context>& store, const LogArg& a) {
  switch (a.kind) {
    case LogArg::Kind::Int: store.push_back(a.i); break;
    case LogArg::Kind::Uint: store.push_back(a.u); break;
    case LogArg::Kind::Double: store.push_back(a.d); break;
    case LogArg::Kind::None: break;
  }
}

std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

}  // namespace

std::string format_record(const LogRecord& r) {
  const char* f = r.fmt != nullptr ? r.fmt : "";
  const std::size_t n = r.nargs <= 4 ? r.nargs : 4;
  fmt::dynamic_format_arg_store<fmt::format_context> store;
  for (std::size_t i = 0; i < n; ++i) push_arg(store, r.args[i]);
  std::string text;
  try {
    text = fmt::vformat(f, store);
  } catch (const fmt::format_error&) {
    text = std::string(f) + " [bad format; args:";
    for (std::size_t i = 0; i < n; ++i) {
      const auto& a = r.args[i];
      text += a.kind == LogArg::Kind::Int    ? fmt::format(" {}", a.i)
              : a.kind == LogArg::Kind::Uint ? fmt::format(" {}", a.u)
                                             : fmt::format(" {}", a.d);
    }
    text += "]";
  }
  if (r.code != 0) text = fmt::format("[code {}] {}", r.code, text);
  return text;
}

bool is_journal_stream(int fd) {
  const char* env = std::getenv("JOURNAL_STREAM");
  if (env == nullptr) return false;
  unsigned long long dev = 0;
  unsigned long long ino = 0;
  if (std::sscanf(env, "%llu:%llu", &dev, &ino) != 2) return false;
  struct stat st {};
  if (fstat(fd, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev &&
         static_cast<unsigned long long>(st.st_ino) == ino;
}

std::shared_ptr<spdlog::logger> make_logger(const char* name) {
  if (auto existing = spdlog::get(name)) return existing;
  std::shared_ptr<spdlog::logger> logger;
  if (is_journal_stream(2)) {
    // The journal stamps time, unit and priority itself; send the bare message.
    logger = std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::systemd_sink_mt>(name));
  } else {
    logger = std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  }
  spdlog::register_logger(logger);
  return logger;
}

LogDrain::LogDrain(LogQueue& q, std::shared_ptr<spdlog::logger> logger, int poll_ms)
    : q_(q),
      logger_(std::move(logger)),
      poll_ms_(poll_ms),
      mono_to_real_ns_(clock_ns(CLOCK_REALTIME) - clock_ns(CLOCK_MONOTONIC)) {}

LogDrain::~LogDrain() { stop(); }

void LogDrain::start() {
  if (run_.exchange(true)) return;
  thread_ = std::thread([this] {
    make_thread_non_realtime();  // formatting and I/O never compete with the cycle
    while (run_.load(std::memory_order_acquire)) {
      drain_once();
      std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms_));
    }
    drain_once();
  });
}

void LogDrain::stop() {
  run_.store(false, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

std::size_t LogDrain::drain_once() {
  std::size_t n = 0;
  LogRecord r;
  while (q_.pop(r)) {
    const auto when = spdlog::log_clock::time_point(std::chrono::duration_cast<spdlog::log_clock::duration>(
        std::chrono::nanoseconds(r.t_ns + mono_to_real_ns_)));
    logger_->log(when, spdlog::source_loc{}, to_spdlog(r.level), format_record(r));
    ++n;
  }
  const std::uint64_t drops = q_.dropped();
  if (drops != reported_drops_) {
    logger_->warn("real-time log queue full: {} record(s) dropped ({} in total)", drops - reported_drops_, drops);
    reported_drops_ = drops;
  }
  if (n > 0) logger_->flush();
  written_.fetch_add(n, std::memory_order_relaxed);
  return n;
}

}  // namespace delta::rt
