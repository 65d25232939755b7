#include "delta/node/telemetry.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>

namespace delta::node {

namespace {
std::size_t round_up_pow2(std::size_t n) {
  std::size_t c = 2;
  while (c < n) c <<= 1;
  return c;
}
}  // namespace

TelemetryRing::TelemetryRing(std::size_t capacity)
    : slots_(new TelemetryRecord[round_up_pow2(capacity)]), mask_(round_up_pow2(capacity) - 1) {}

bool TelemetryRing::push(const TelemetryRecord& r) noexcept {
  const std::uint64_t h = head_.load(std::memory_order_relaxed);
  if (h - tail_.load(std::memory_order_acquire) > mask_) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  slots_[h & mask_] = r;
  head_.store(h + 1, std::memory_order_release);
  return true;
}

bool TelemetryRing::pop(TelemetryRecord& r) noexcept {
  const std::uint64_t t = tail_.load(std::memory_order_relaxed);
  if (t == head_.load(std::memory_order_acquire)) return false;
  r = slots_[t & mask_];
  tail_.store(t + 1, std::memory_order_release);
  return true;
}

const char* telemetry_csv_header() {
  return "cycle,t_s,state,latency_us,pose_flags,guard,x_d,y_d,z_d,phi_d,x,y,z,"
         "q_d1,q_d2,q_d3,q_d4,qd_d1,qd_d2,qd_d3,qd_d4,q1,q2,q3,q4,qd1,qd2,qd3,qd4,"
         "tau_ff1,tau_ff2,tau_ff3,tau_ff4,tau_cmd1,tau_cmd2,tau_cmd3,tau_cmd4,tau1,tau2,tau3,tau4,"
         "payload_est,payload_belief";
}

void write_telemetry_csv(std::FILE* f, const TelemetryRecord& r, std::int64_t t0_ns) {
  std::fprintf(f, "%llu,%.17g,%u,%.17g,%u,%u", static_cast<unsigned long long>(r.cycle),
               1e-9 * static_cast<double>(r.t_ns - t0_ns), static_cast<unsigned>(r.state),
               1e-3 * static_cast<double>(r.latency_ns), static_cast<unsigned>(r.pose_flags),
               static_cast<unsigned>(r.guard));
  auto put = [f](const auto& a) {
    for (double v : a) std::fprintf(f, ",%.17g", v);
  };
  put(r.p_d);
  put(r.p);
  put(r.q_d);
  put(r.qd_d);
  put(r.q);
  put(r.qd);
  put(r.tau_ff);
  put(r.tau_cmd);
  put(r.tau);
  std::fprintf(f, ",%.17g,%.17g\n", r.payload_est, r.payload_belief);
}

TelemetryWriter::TelemetryWriter(TelemetryRing& ring, int fd, int poll_ms, std::size_t max_pending)
    : ring_(ring), fd_(fd), poll_ms_(poll_ms), max_pending_(max_pending) {
  fmt_ = ::fmemopen(line_.data(), line_.size(), "w");
  pending_.reserve(max_pending_ + line_.size());
}

TelemetryWriter::~TelemetryWriter() {
  stop();
  if (fmt_ != nullptr) std::fclose(fmt_);
}

void TelemetryWriter::start() {
  if (run_.exchange(true)) return;
  thread_ = std::thread([this] {
    while (run_.load(std::memory_order_relaxed)) {
      drain_once();
      std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms_));
    }
  });
}

void TelemetryWriter::stop(int flush_ms) {
  run_.store(false);
  if (thread_.joinable()) thread_.join();
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(flush_ms);
  for (;;) {
    drain_once();
    const bool empty = pending_off_ >= pending_.size();
    if ((empty && drain_once() == 0) || error_.load() != 0 || std::chrono::steady_clock::now() >= end) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // What the output did not take in time is lost: counted, not waited for.
  lost_.fetch_add(pending_records_, std::memory_order_relaxed);
  pending_records_ = 0;
  pending_.clear();
  pending_off_ = 0;
}

bool TelemetryWriter::flush_pending() {
  while (pending_off_ < pending_.size()) {
    const ssize_t n = ::write(fd_, pending_.data() + pending_off_, pending_.size() - pending_off_);
    if (n > 0) {
      const auto b = pending_.begin() + static_cast<std::ptrdiff_t>(pending_off_);
      const auto lines = static_cast<std::uint64_t>(std::count(b, b + n, '\n'));
      written_.fetch_add(lines, std::memory_order_relaxed);
      pending_records_ -= std::min(pending_records_, lines);
      pending_off_ += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return false;  // the reader is behind
    error_.store(n < 0 ? errno : EIO, std::memory_order_relaxed);
    lost_.fetch_add(pending_records_, std::memory_order_relaxed);
    pending_records_ = 0;
    pending_.clear();
    pending_off_ = 0;
    return false;
  }
  pending_.clear();
  pending_off_ = 0;
  return true;
}

std::size_t TelemetryWriter::drain_once() {
  if (fd_ < 0 || fmt_ == nullptr) return 0;
  if (!header_done_) {
    pending_ += telemetry_csv_header();
    pending_ += '\n';
    header_done_ = true;
  }
  TelemetryRecord r;
  std::size_t n = 0;
  flush_pending();
  while (pending_.size() - pending_off_ < max_pending_ && ring_.pop(r)) {
    ++n;
    if (error_.load(std::memory_order_relaxed) != 0) {
      lost_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    if (!have_t0_) {
      t0_ = r.t_ns;
      have_t0_ = true;
    }
    std::rewind(fmt_);
    write_telemetry_csv(fmt_, r, t0_);
    std::fflush(fmt_);
    const long len = std::ftell(fmt_);
    if (len > 0) {
      pending_.append(line_.data(), static_cast<std::size_t>(len));
      ++pending_records_;
    }
    if (pending_.size() - pending_off_ >= 65536) flush_pending();
  }
  flush_pending();
  return n;
}

}  // namespace delta::node
