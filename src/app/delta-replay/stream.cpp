#include "stream.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace delta::replay {
namespace {

// Quintic smootherstep S(u) = 10u^3 - 15u^4 + 6u^5, its derivative and integral.
double smooth(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double smooth_d(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }
double smooth_int(double u) { return u * u * u * u * (2.5 + u * (-3.0 + u)); }  // F(1) = 1/2

model::CartesianSample lerp(const model::CartesianSample& a, const model::CartesianSample& b,
                            double t) {
  const double w = (t - a.t) / (b.t - a.t);
  model::CartesianSample s;
  s.t = t;
  s.p = a.p + w * (b.p - a.p);
  s.pd = a.pd + w * (b.pd - a.pd);
  s.pdd = a.pdd + w * (b.pdd - a.pdd);
  s.phi = a.phi + w * (b.phi - a.phi);
  s.phid = a.phid + w * (b.phid - a.phid);
  s.phidd = a.phidd + w * (b.phidd - a.phidd);
  return s;
}

}  // namespace

double TrajectorySource::start() const {
  return test_trajectory ? t0 : (samples.empty() ? 0.0 : samples.front().t);
}

double TrajectorySource::end() const {
  return test_trajectory ? t0 + duration : (samples.empty() ? 0.0 : samples.back().t);
}

model::CartesianSample TrajectorySource::at(double t) const {
  t = std::clamp(t, start(), end());
  if (test_trajectory) return model::test_trajectory(t);
  const auto it = std::upper_bound(samples.begin(), samples.end(), t,
                                   [](double v, const model::CartesianSample& s) { return v < s.t; });
  if (it == samples.begin()) return samples.front();
  if (it == samples.end()) return samples.back();
  return lerp(*(it - 1), *it, t);
}

TimeWarp time_warp(double tau, double t0, double length, double ramp) {
  TimeWarp w;
  if (tau <= 0.0) return {t0, ramp > 0.0 ? 0.0 : 1.0, 0.0};
  if (ramp <= 0.0) {
    if (tau <= length) return {t0 + tau, 1.0, 0.0};
    return {t0 + length, 0.0, 0.0};
  }
  if (tau < ramp) {
    const double u = tau / ramp;
    return {t0 + ramp * smooth_int(u), smooth(u), smooth_d(u) / ramp};
  }
  if (tau <= length) return {t0 + tau - 0.5 * ramp, 1.0, 0.0};
  if (tau < length + ramp) {
    const double v = (length + ramp - tau) / ramp;
    return {t0 + length - ramp * smooth_int(v), smooth(v), -smooth_d(v) / ramp};
  }
  w.sigma = t0 + length;
  w.sigma_d = 0.0;
  w.sigma_dd = 0.0;
  return w;
}

PoseStream::PoseStream(const TrajectorySource& src, StreamOptions opt) : opt_(std::move(opt)) {
  if (!(opt_.rate_hz > 0.0) || !std::isfinite(opt_.rate_hz))
    throw std::invalid_argument("rate must be > 0 Hz");
  if (!(opt_.ramp_in >= 0.0) || !(opt_.hold >= 0.0) || !std::isfinite(opt_.ramp_in + opt_.hold))
    throw std::invalid_argument("ramp-in and hold must be >= 0 s");
  if (!src.test_trajectory && src.samples.size() < 2)
    throw std::invalid_argument("the trajectory needs at least two samples");
  if (src.test_trajectory && !(src.duration > 0.0))
    throw std::invalid_argument("the test trajectory's duration must be > 0 s");
  if (opt_.with_derivatives && !src.test_trajectory && !src.has_derivatives)
    throw std::invalid_argument(
        "--with-derivatives needs a CSV with the eight derivative columns (xd ... phidd)");
  const double length = src.end() - src.start();
  if (opt_.ramp_in > length)
    throw std::invalid_argument("ramp-in (" + std::to_string(opt_.ramp_in) +
                                " s) is longer than the trajectory (" + std::to_string(length) + " s)");
  duration_ = length + opt_.ramp_in + opt_.hold;

  // Sets j = 0 .. while tau_j <= duration (to a nanosecond).
  const double T = 1.0 / opt_.rate_hz;
  const auto n_total = static_cast<std::int64_t>(std::floor(duration_ * opt_.rate_hz + 1e-6));
  const std::int64_t n = n_total - static_cast<std::int64_t>(opt_.lead) + 1;
  if (n <= 0) throw std::invalid_argument("the trajectory is shorter than the lead");
  sets_.reserve(static_cast<std::size_t>(n));
  control::PoseFrameLayout layout;
  layout.format = opt_.format;
  std::array<canopen::CanFrame, 5> frames{};
  const std::uint32_t modulus = control::counter_modulus(opt_.format);
  for (std::int64_t j = 0; j < n; ++j) {
    const double tau = static_cast<double>(j + static_cast<std::int64_t>(opt_.lead)) * T;
    const TimeWarp w = time_warp(tau, src.start(), length, opt_.ramp_in);
    const model::CartesianSample s = src.at(w.sigma);
    control::PoseMessage m;
    m.counter = static_cast<std::uint16_t>(static_cast<std::uint64_t>(j + opt_.lead) % modulus);
    m.sample.t = tau;
    m.sample.p = s.p;
    m.sample.phi = s.phi;
    if (opt_.with_derivatives) {
      m.has_velocity = true;
      m.has_acceleration = true;
      m.sample.pd = s.pd * w.sigma_d;
      m.sample.pdd = s.pdd * (w.sigma_d * w.sigma_d) + s.pd * w.sigma_dd;
      m.sample.phid = s.phid * w.sigma_d;
      m.sample.phidd = s.phidd * (w.sigma_d * w.sigma_d) + s.phid * w.sigma_dd;
    }
    control::PoseEncodeStatus st{};
    if (control::encode_pose(layout, m, frames, st) == 0)
      throw std::invalid_argument("the pose at t = " + std::to_string(w.sigma) +
                                  " s does not fit the pose frames (range)");
    sets_.push_back(m);
  }
}

double PoseStream::tau(std::size_t j) const {
  return static_cast<double>(j + opt_.lead) / opt_.rate_hz;
}

bool PoseStream::has(const std::vector<std::uint64_t>& v, std::uint64_t k) {
  return std::find(v.begin(), v.end(), k) != v.end();
}

bool PoseStream::finished() const { return k_ + skips_ >= sets_.size(); }

PoseStream::Answer PoseStream::next(control::PoseMessage& out) {
  const std::uint64_t k = k_++;
  if (has(opt_.skip_at, k)) ++skips_;
  const std::uint64_t j = k + skips_;
  if (j >= sets_.size()) return Answer::Done;
  for (const std::uint64_t s : opt_.stop_at)
    if (k >= s) return Answer::Silent;
  if (has(opt_.drop_at, k)) return Answer::Silent;
  std::uint64_t src = j;
  if (has(opt_.repeat_at, k) && j >= 1) src = j - 1;
  if (has(opt_.backwards_at, k) && j >= 2) src = j - 2;
  out = sets_[src];
  if (has(opt_.nan_at, k)) out.sample.p.x() = std::numeric_limits<double>::quiet_NaN();
  if (has(opt_.inf_at, k)) {
    out.sample.p.x() = std::numeric_limits<double>::infinity();
    out.sample.p.z() = -std::numeric_limits<double>::infinity();
  }
  for (const JumpFault& f : opt_.jump_at)
    if (k >= f.at) out.sample.p.x() += f.metres;
  return Answer::Send;
}

}  // namespace delta::replay
