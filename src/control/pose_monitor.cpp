#include "delta/control/pose_monitor.hpp"

#include <cmath>

namespace delta::control {
namespace {

bool finite_message(const PoseMessage& m) {
  const auto& s = m.sample;
  return s.p.allFinite() && s.pd.allFinite() && s.pdd.allFinite() && std::isfinite(s.phi) &&
         std::isfinite(s.phid) && std::isfinite(s.phidd);
}

}  // namespace

void PoseMonitor::reset() {
  have_last_ = false;
  have_counter_ = false;
  n_.consecutive_unusable = 0;
}

PoseCheck PoseMonitor::check(const PoseMessage* msg, std::uint64_t rx_time_ns,
                             std::uint64_t sync_time_ns) {
  PoseCheck r;
  ++n_.cycles;
  if (msg == nullptr) {
    r.flags = kPoseMissing;
    ++n_.missing;
    ++n_.consecutive_unusable;
    return r;
  }
  ++n_.received;
  const PoseMessage& m = *msg;

  if (rx_time_ns != 0 && sync_time_ns != 0 && rx_time_ns > sync_time_ns) {
    const std::uint64_t delay = rx_time_ns - sync_time_ns;
    r.delay_s = static_cast<double>(delay) * 1e-9;
    if (delay > cfg_.late_ns) {
      r.flags |= kPoseLate;
      ++n_.late;
    }
  }

  // Counter: k = number of cycles since the last accepted set.
  std::uint32_t k = 1;
  if (have_counter_) {
    const std::uint32_t mod = cfg_.counter_modulus;
    k = (static_cast<std::uint32_t>(m.counter) + mod - last_counter_) % mod;
    if (k == 0) {
      r.flags |= kPoseRepeated;
      ++n_.repeated;
    } else if (k > mod / 2) {
      r.flags |= kPoseOutOfOrder;
      ++n_.out_of_order;
    } else if (k > 1) {
      r.flags |= kPoseSkipped;
      r.skipped = k - 1;
      ++n_.skip_events;
      n_.skipped_values += k - 1;
    }
  }

  if (!finite_message(m)) {
    r.flags |= kPoseNonFinite;
    ++n_.non_finite;
  } else {
    if (!in_workspace(cfg_.workspace, m.sample.p, m.sample.phi)) {
      r.flags |= kPoseOutOfWorkspace;
      ++n_.out_of_workspace;
    }
    // Steps the velocity and acceleration bounds allow over k cycles.
    const auto& s = m.sample;
    bool jump = false;
    if (m.has_velocity &&
        (s.pd.norm() > cfg_.v_max + cfg_.velocity_tolerance ||
         std::abs(s.phid) > cfg_.phid_max + cfg_.velocity_tolerance))
      jump = true;
    if (m.has_acceleration && (s.pdd.norm() > cfg_.a_max || std::abs(s.phidd) > cfg_.phidd_max))
      jump = true;
    // Motion is compared with the last usable set, which may be older than the last
    // set received (a bad set in between).
    const std::uint32_t mod = cfg_.counter_modulus;
    const std::uint32_t km =
        have_last_ ? (static_cast<std::uint32_t>(m.counter) + mod - last_.counter) % mod : 0;
    if (have_last_ && (r.flags & (kPoseRepeated | kPoseOutOfOrder)) == 0 && km > 0 &&
        km <= mod / 2) {
      const double T = static_cast<double>(km) * cfg_.period;
      const auto& s0 = last_.sample;
      const double tol = cfg_.position_tolerance;
      if ((s.p - s0.p).norm() > cfg_.v_max * T + tol ||
          std::abs(s.phi - s0.phi) > cfg_.phid_max * T + tol)
        jump = true;
      if (last_.has_velocity) {
        // With |a| <= a_max: |p - p0 - v0 T| <= a_max T^2 / 2.
        if ((s.p - s0.p - s0.pd * T).norm() > 0.5 * cfg_.a_max * T * T + tol ||
            std::abs(s.phi - s0.phi - s0.phid * T) > 0.5 * cfg_.phidd_max * T * T + tol)
          jump = true;
        if (m.has_velocity &&
            ((s.pd - s0.pd).norm() > cfg_.a_max * T + cfg_.velocity_tolerance ||
             std::abs(s.phid - s0.phid) > cfg_.phidd_max * T + cfg_.velocity_tolerance))
          jump = true;
      }
    }
    if (jump) {
      r.flags |= kPoseJump;
      ++n_.jumps;
    }
  }
  if (!have_last_) r.flags |= kPoseFirst;

  if (r.usable()) {
    ++n_.usable;
    n_.consecutive_unusable = 0;
    last_ = m;
    have_last_ = true;
    last_counter_ = m.counter;
    have_counter_ = true;
  } else {
    ++n_.consecutive_unusable;
    // A bad set still advances the counter reference when it is new, so a following
    // good set is not reported as skipped; the motion reference stays at last_.
    if ((r.flags & (kPoseRepeated | kPoseOutOfOrder)) == 0) {
      last_counter_ = m.counter;
      have_counter_ = true;
    }
  }
  return r;
}

}  // namespace delta::control
