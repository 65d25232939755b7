#pragma once
// Pose stream monitor: per cycle, the pose set received for this cycle (or none) is
// checked for missing, late, repeated, out-of-order, skipped, jumping, non-finite and
// out-of-workspace poses. Pure and allocation-free; counters for statistics.
#include <cstdint>

#include "delta/control/limits.hpp"
#include "delta/control/pose_frames.hpp"

namespace delta::control {

struct PoseMonitorConfig {
  double period = 2e-3;        ///< cycle period [s]
  double v_max = 10.0;         ///< Cartesian speed bound of the stream [m/s]
  double a_max = 300.0;        ///< Cartesian acceleration bound [m/s^2]
  double phid_max = 60.0;      ///< [rad/s]
  double phidd_max = 2000.0;   ///< [rad/s^2]
  double position_tolerance = 1e-6;  ///< slack for quantisation and rounding [m, rad]
  double velocity_tolerance = 2e-3;  ///< slack on velocity checks [m/s, rad/s]
  std::uint64_t late_ns = 500'000;   ///< a set received later than this after SYNC is late
  std::uint32_t counter_modulus = 256;
  Workspace workspace;
};

/// Condition bits of one check.
enum PoseFlag : std::uint16_t {
  kPoseMissing = 1u << 0,
  kPoseLate = 1u << 1,
  kPoseRepeated = 1u << 2,
  kPoseOutOfOrder = 1u << 3,
  kPoseSkipped = 1u << 4,
  kPoseJump = 1u << 5,
  kPoseNonFinite = 1u << 6,
  kPoseOutOfWorkspace = 1u << 7,
  kPoseFirst = 1u << 8,  ///< first pose after reset(): no history to compare with
};

/// Which conditions make a pose unusable: not new (missing, repeated, out of order)
/// or not trustworthy (jump, non-finite, outside the workspace). Late and skipped
/// poses are used and only counted.
inline constexpr std::uint16_t kPoseNotNew = kPoseMissing | kPoseRepeated | kPoseOutOfOrder;
inline constexpr std::uint16_t kPoseBad = kPoseJump | kPoseNonFinite | kPoseOutOfWorkspace;

struct PoseCheck {
  std::uint16_t flags = 0;
  std::uint32_t skipped = 0;  ///< counter values skipped (kPoseSkipped)
  double delay_s = 0.0;       ///< receive time after SYNC (if timestamps given)
  [[nodiscard]] bool usable() const { return (flags & (kPoseNotNew | kPoseBad)) == 0; }
  [[nodiscard]] bool bad() const { return (flags & kPoseBad) != 0; }
};

struct PoseMonitorCounters {
  std::uint64_t cycles = 0;
  std::uint64_t received = 0;
  std::uint64_t usable = 0;
  std::uint64_t missing = 0;
  std::uint64_t late = 0;
  std::uint64_t repeated = 0;
  std::uint64_t out_of_order = 0;
  std::uint64_t skip_events = 0;
  std::uint64_t skipped_values = 0;
  std::uint64_t jumps = 0;
  std::uint64_t non_finite = 0;
  std::uint64_t out_of_workspace = 0;
  std::uint32_t consecutive_unusable = 0;  ///< cycles since the last usable pose
};

class PoseMonitor {
 public:
  PoseMonitor() = default;
  explicit PoseMonitor(const PoseMonitorConfig& c) : cfg_(c) {}

  /// Checks this cycle's pose. `msg` = nullptr when none arrived. `rx_time_ns` and
  /// `sync_time_ns` (same clock) give the delay; pass 0 for either to skip the check.
  PoseCheck check(const PoseMessage* msg, std::uint64_t rx_time_ns, std::uint64_t sync_time_ns);

  /// Forgets the history: the next pose is checked without reference to earlier ones.
  void reset();

  [[nodiscard]] const PoseMonitorCounters& counters() const { return n_; }
  [[nodiscard]] bool has_last_good() const { return have_last_; }
  /// The last usable pose.
  [[nodiscard]] const PoseMessage& last_good() const { return last_; }
  [[nodiscard]] const PoseMonitorConfig& config() const { return cfg_; }

 private:
  PoseMonitorConfig cfg_{};
  PoseMonitorCounters n_{};
  PoseMessage last_{};
  bool have_last_ = false;
  bool have_counter_ = false;
  std::uint16_t last_counter_ = 0;
};

}  // namespace delta::control
