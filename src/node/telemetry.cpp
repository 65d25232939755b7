#include "delta/node/telemetry.hpp"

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
         "tau_ff1,tau_ff2,tau_ff3,tau_ff4,tau_cmd1,tau_cmd2,tau_cmd3,tau_cmd4,tau1,tau2,tau3,tau4";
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
  std::fputc('\n', f);
}

TelemetryWriter::TelemetryWriter(TelemetryRing& ring, std::FILE* out, int poll_ms)
    : ring_(ring), out_(out), poll_ms_(poll_ms) {}

TelemetryWriter::~TelemetryWriter() { stop(); }

void TelemetryWriter::start() {
  if (run_.exchange(true)) return;
  thread_ = std::thread([this] {
    while (run_.load(std::memory_order_relaxed)) {
      drain_once();
      std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms_));
    }
  });
}

void TelemetryWriter::stop() {
  run_.store(false);
  if (thread_.joinable()) thread_.join();
  drain_once();
  if (out_ != nullptr) std::fflush(out_);
}

std::size_t TelemetryWriter::drain_once() {
  if (out_ == nullptr) return 0;
  if (!header_done_) {
    std::fprintf(out_, "%s\n", telemetry_csv_header());
    header_done_ = true;
  }
  TelemetryRecord r;
  std::size_t n = 0;
  while (ring_.pop(r)) {
    if (!have_t0_) {
      t0_ = r.t_ns;
      have_t0_ = true;
    }
    write_telemetry_csv(out_, r, t0_);
    ++n;
  }
  if (n) written_.fetch_add(n, std::memory_order_relaxed);
  return n;
}

}  // namespace delta::node
