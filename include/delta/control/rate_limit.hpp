#pragma once
// A value that follows a target at a bounded rate: the model's payload belief moving to
// what the operator (deltactl payload KG) or an online estimator asks for, without a
// step in the commanded torque. The target may be set from any thread; the value moves
// only in step(), on the cycle thread, by at most rate * dt per call, and is readable
// from any thread. Lock-free (std::atomic<double>), no allocation: real-time safe.
//
// rate = 0 means no limit: step() takes the target at once (a step, as without a ramp).
#include <algorithm>
#include <atomic>
#include <cmath>

namespace delta::control {

class RateLimitedValue {
 public:
  /// `value` is where it starts (and its first target); `rate` per second, >= 0.
  explicit RateLimitedValue(double value = 0.0, double rate = 0.0) noexcept
      : target_(value), value_(value), rate_(rate) {}

  /// Any thread: where the value is to go.
  void set_target(double v) noexcept { target_.store(v, std::memory_order_relaxed); }
  [[nodiscard]] double target() const noexcept { return target_.load(std::memory_order_relaxed); }
  /// Any thread: the value as the last step() left it.
  [[nodiscard]] double value() const noexcept { return value_.load(std::memory_order_relaxed); }
  [[nodiscard]] double rate() const noexcept { return rate_; }
  /// Load time (not while step() runs on another thread).
  void set_rate(double r) noexcept { rate_ = r; }
  /// Load time: value and target to `v` at once.
  void reset(double v) noexcept {
    target_.store(v, std::memory_order_relaxed);
    value_.store(v, std::memory_order_relaxed);
  }

  /// Cycle thread: move toward the target by at most rate * dt [s]; returns the new value.
  double step(double dt) noexcept {
    const double t = target_.load(std::memory_order_relaxed);
    double v = value_.load(std::memory_order_relaxed);
    if (rate_ <= 0.0 || !(dt > 0.0)) {
      v = rate_ <= 0.0 ? t : v;
    } else {
      const double d = rate_ * dt;
      v = std::clamp(t, v - d, v + d);
    }
    value_.store(v, std::memory_order_relaxed);
    return v;
  }
  /// Seconds the value still needs to reach the target at the rate (0 when there).
  [[nodiscard]] double time_to_target() const noexcept {
    const double gap = std::abs(target() - value());
    return rate_ > 0.0 ? gap / rate_ : 0.0;
  }

 private:
  std::atomic<double> target_;
  std::atomic<double> value_;
  double rate_;
};

}  // namespace delta::control
