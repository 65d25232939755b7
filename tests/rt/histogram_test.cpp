#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "delta/rt/histogram.hpp"

using namespace delta::rt;

TEST(Histogram, BucketsAreExactAtTheLowEndAndContiguous) {
  for (std::int64_t v = 0; v < 2 * hist::kSub; ++v) {
    EXPECT_EQ(hist::bucket_of(v), static_cast<std::size_t>(v));
    EXPECT_EQ(hist::bucket_low(hist::bucket_of(v)), v);
    EXPECT_EQ(hist::bucket_high(hist::bucket_of(v)), v);
  }
  // Every bucket starts right after the previous one ends, and values map back.
  for (std::size_t b = 1; b + 1 < hist::kBuckets; ++b) {
    ASSERT_EQ(hist::bucket_low(b), hist::bucket_high(b - 1) + 1) << b;
    ASSERT_EQ(hist::bucket_of(hist::bucket_low(b)), b);
    ASSERT_EQ(hist::bucket_of(hist::bucket_high(b)), b);
  }
  EXPECT_EQ(hist::bucket_of(-5), 0U);
  EXPECT_EQ(hist::bucket_of(INT64_MAX), hist::kBuckets - 1);
}

TEST(Histogram, RelativeBucketWidthIsBounded) {
  for (std::size_t b = 2 * hist::kSub; b + 1 < hist::kBuckets; ++b) {
    const double lo = static_cast<double>(hist::bucket_low(b));
    const double width = static_cast<double>(hist::bucket_high(b) - hist::bucket_low(b) + 1);
    ASSERT_LE(width / lo, 1.0 / static_cast<double>(hist::kSub) + 1e-15) << b;
  }
}

TEST(Histogram, QuantilesNeverUnderstateAndStayWithinOneBucket) {
  std::mt19937_64 rng(42);
  std::lognormal_distribution<double> dist(9.0, 1.5);  // around 8 us, long tail
  Histogram h;
  std::vector<std::int64_t> v;
  for (int i = 0; i < 20000; ++i) {
    const auto x = static_cast<std::int64_t>(dist(rng));
    v.push_back(x);
    h.record(x);
  }
  std::sort(v.begin(), v.end());
  for (double q : {0.01, 0.5, 0.9, 0.99, 0.999}) {
    const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    const std::int64_t exact = v[rank - 1];
    const std::int64_t got = h.quantile(q);
    EXPECT_GE(got, exact) << q;
    EXPECT_LE(static_cast<double>(got), static_cast<double>(exact) * (1.0 + 1.0 / hist::kSub) + 1.0) << q;
  }
  const Summary s = h.summary();
  EXPECT_EQ(s.count, v.size());
  EXPECT_EQ(s.min, v.front());
  EXPECT_EQ(s.max, v.back());
  EXPECT_LE(s.p50, s.p90);
  EXPECT_LE(s.p90, s.p99);
  EXPECT_LE(s.p99, s.p999);
  EXPECT_LE(s.p999, s.max);
  double sum = 0;
  for (auto x : v) sum += static_cast<double>(x);
  EXPECT_DOUBLE_EQ(s.mean, sum / static_cast<double>(v.size()));
}

TEST(Histogram, EmptyAndSingleValue) {
  Histogram h;
  EXPECT_EQ(h.summary().count, 0U);
  EXPECT_EQ(h.quantile(0.5), 0);
  h.record(123456789);
  const Summary s = h.summary();
  EXPECT_EQ(s.p50, 123456789);  // clipped to the exact maximum
  EXPECT_EQ(s.max, 123456789);
  EXPECT_EQ(s.min, 123456789);
}
