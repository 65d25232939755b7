#include "delta/rt/stats.hpp"

#include <cmath>

namespace delta::rt {

namespace {
constexpr auto kRelaxed = std::memory_order_relaxed;
}

std::int64_t Histogram::quantile(double q) const noexcept {
  if (count_ == 0) return 0;
  if (!(q > 0.0)) return min_;
  if (q >= 1.0) return max_;
  // Rank of the requested sample, 1-based: the smallest r with r >= q * n.
  const double target = std::ceil(q * static_cast<double>(count_));
  const auto rank = static_cast<std::uint64_t>(target < 1.0 ? 1.0 : target);
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < counts_.size(); ++b) {
    seen += counts_[b];
    if (seen >= rank) {
      const std::int64_t hi = hist::bucket_high(b);
      return hi < max_ ? hi : max_;
    }
  }
  return max_;
}

Summary Histogram::summary() const noexcept {
  Summary s;
  s.count = count_;
  if (count_ == 0) return s;
  s.min = min_;
  s.max = max_;
  s.p50 = quantile(0.50);
  s.p90 = quantile(0.90);
  s.p99 = quantile(0.99);
  s.p999 = quantile(0.999);
  s.mean = sum_ / static_cast<double>(count_);
  return s;
}

// The writer is the only thread that stores, so plain load + store (no read-modify-write)
// is enough; the stores are atomic so that a concurrent reader never sees a torn word.
void CycleStats::AtomicHist::record(std::int64_t v) noexcept {
  auto& c = counts[hist::bucket_of(v)];
  c.store(c.load(kRelaxed) + 1, kRelaxed);
  const std::uint64_t n = count.load(kRelaxed);
  if (n == 0 || v < min.load(kRelaxed)) min.store(v, kRelaxed);
  if (n == 0 || v > max.load(kRelaxed)) max.store(v, kRelaxed);
  count.store(n + 1, kRelaxed);
  sum.store(sum.load(kRelaxed) + static_cast<double>(v), kRelaxed);
}

void CycleStats::AtomicHist::copy_to(Histogram& h) const noexcept {
  std::array<std::uint64_t, hist::kBuckets> c;
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = counts[i].load(kRelaxed);
  h.assign(c, count.load(kRelaxed), min.load(kRelaxed), max.load(kRelaxed), sum.load(kRelaxed));
}

void CycleStats::AtomicHist::clear() noexcept {
  for (auto& c : counts) c.store(0, kRelaxed);
  count.store(0, kRelaxed);
  min.store(0, kRelaxed);
  max.store(0, kRelaxed);
  sum.store(0.0, kRelaxed);
}

void CycleStats::record(std::int64_t latency_ns, std::int64_t compute_ns, std::uint32_t missed,
                        std::int64_t overrun_ns) noexcept {
  const std::uint64_t s = seq_.load(kRelaxed);
  seq_.store(s + 1, kRelaxed);  // odd: write in progress
  std::atomic_thread_fence(std::memory_order_release);
  latency_.record(latency_ns);
  compute_.record(compute_ns);
  cycles_.store(cycles_.load(kRelaxed) + 1, kRelaxed);
  if (missed > 0) {
    overruns_.store(overruns_.load(kRelaxed) + 1, kRelaxed);
    missed_.store(missed_.load(kRelaxed) + missed, kRelaxed);
    if (overrun_ns > worst_overrun_.load(kRelaxed)) worst_overrun_.store(overrun_ns, kRelaxed);
  }
  seq_.store(s + 2, std::memory_order_release);  // even: consistent
}

unsigned CycleStats::snapshot(StatsSnapshot& out) const noexcept {
  for (unsigned retries = 0;; ++retries) {
    const std::uint64_t s0 = seq_.load(std::memory_order_acquire);
    if (s0 & 1U) continue;  // writer active
    out.cycles = cycles_.load(kRelaxed);
    out.overruns = overruns_.load(kRelaxed);
    out.missed = missed_.load(kRelaxed);
    out.worst_overrun_ns = worst_overrun_.load(kRelaxed);
    latency_.copy_to(out.latency);
    compute_.copy_to(out.compute);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(kRelaxed) == s0) return retries;
  }
}

void CycleStats::reset() noexcept {
  const std::uint64_t s = seq_.load(kRelaxed);
  seq_.store(s + 1, kRelaxed);
  std::atomic_thread_fence(std::memory_order_release);
  cycles_.store(0, kRelaxed);
  overruns_.store(0, kRelaxed);
  missed_.store(0, kRelaxed);
  worst_overrun_.store(0, kRelaxed);
  latency_.clear();
  compute_.clear();
  seq_.store(s + 2, std::memory_order_release);
}

}  // namespace delta::rt
