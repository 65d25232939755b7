#pragma once
// A fixed log-linear histogram of non-negative durations in nanoseconds (the layout of
// HdrHistogram): values below 2^(kSubBits+1) ns have a bucket each (1 ns resolution);
// above, every power of two is split into 2^kSubBits equal buckets, so the relative
// bucket width is at most 2^-kSubBits (0.78 %). Values up to 2^kMaxExp ns (about 18 min)
// are resolved; larger ones land in the last bucket (their exact maximum is still kept).
// No heap: the counts are a fixed array; record() is a few integer operations.
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

namespace delta::rt {

namespace hist {
inline constexpr int kSubBits = 7;                      ///< 128 buckets per octave
inline constexpr std::int64_t kSub = 1LL << kSubBits;  ///< sub-buckets per octave
inline constexpr int kMaxExp = 40;                      ///< top octave: [2^40, 2^41) ns
inline constexpr std::size_t kBuckets =
    static_cast<std::size_t>(2 * kSub + (kMaxExp - kSubBits) * kSub);

/// Bucket index of value v [ns] (negative values count as 0).
constexpr std::size_t bucket_of(std::int64_t v) noexcept {
  if (v < 2 * kSub) return v < 0 ? 0 : static_cast<std::size_t>(v);
  const auto u = static_cast<std::uint64_t>(v);
  const int e = static_cast<int>(std::bit_width(u)) - 1;  // floor(log2 v) >= kSubBits + 1
  if (e > kMaxExp) return kBuckets - 1;
  const auto sub = static_cast<std::int64_t>(u >> (e - kSubBits)) - kSub;  // 0 .. kSub-1
  return static_cast<std::size_t>(2 * kSub + (e - kSubBits - 1) * kSub + sub);
}

/// Smallest value that falls in bucket b [ns].
constexpr std::int64_t bucket_low(std::size_t b) noexcept {
  const auto i = static_cast<std::int64_t>(b);
  if (i < 2 * kSub) return i;
  const std::int64_t octave = (i - 2 * kSub) / kSub;  // 0 for [2^(kSubBits+1), ...)
  const std::int64_t sub = (i - 2 * kSub) % kSub;
  const int e = static_cast<int>(octave) + kSubBits + 1;
  return (kSub + sub) << (e - kSubBits);
}

/// Largest value that falls in bucket b [ns].
constexpr std::int64_t bucket_high(std::size_t b) noexcept {
  if (b + 1 >= kBuckets) return INT64_MAX;
  return bucket_low(b + 1) - 1;
}
}  // namespace hist

/// Percentiles of one histogram. All values in nanoseconds. A percentile is the upper
/// edge of the bucket that holds it, clipped to the exact maximum: it never understates.
struct Summary {
  std::uint64_t count = 0;
  std::int64_t min = 0;
  std::int64_t p50 = 0;
  std::int64_t p90 = 0;
  std::int64_t p99 = 0;
  std::int64_t p999 = 0;
  std::int64_t max = 0;
  double mean = 0.0;
};

/// Plain (single-threaded) histogram. For a histogram shared with a reader thread see
/// CycleStats, which keeps the same layout in atomics behind a seqlock.
class Histogram {
 public:
  void record(std::int64_t v) noexcept {
    ++counts_[hist::bucket_of(v)];
    if (count_ == 0 || v < min_) min_ = v;
    if (count_ == 0 || v > max_) max_ = v;
    ++count_;
    sum_ += static_cast<double>(v);
  }
  void clear() noexcept { *this = Histogram{}; }

  std::uint64_t count() const noexcept { return count_; }
  std::int64_t min() const noexcept { return min_; }
  std::int64_t max() const noexcept { return max_; }
  double sum() const noexcept { return sum_; }
  const std::array<std::uint64_t, hist::kBuckets>& counts() const noexcept { return counts_; }

  /// Value at quantile q in [0, 1] (0 if empty). See Summary for the rounding.
  std::int64_t quantile(double q) const noexcept;
  Summary summary() const noexcept;

  /// Restores a histogram from its parts (used by the snapshot reader).
  void assign(const std::array<std::uint64_t, hist::kBuckets>& counts, std::uint64_t count,
              std::int64_t min, std::int64_t max, double sum) noexcept {
    counts_ = counts;
    count_ = count;
    min_ = min;
    max_ = max;
    sum_ = sum;
  }

 private:
  std::array<std::uint64_t, hist::kBuckets> counts_{};
  std::uint64_t count_ = 0;
  std::int64_t min_ = 0;
  std::int64_t max_ = 0;
  double sum_ = 0.0;
};

}  // namespace delta::rt
