#pragma once
// Events the cycle reports to a non-real-time logger: plain codes in a fixed-size list
// (no strings built, no allocation). Persistent conditions are reported on their
// rising edge; counters in the controller's statistics count every cycle.
#include <array>
#include <cstdint>

namespace delta::control {

enum class EventCode : std::uint8_t {
  StateChanged,        ///< value = new SupervisorState, index = old state
  PoseMissing,         ///< no pose for this cycle
  PoseLate,            ///< value = delay after SYNC [s]
  PoseRepeated,        ///< same counter as the previous set
  PoseOutOfOrder,      ///< counter went backwards
  PoseSkipped,         ///< value = number of counter values skipped
  PoseJump,            ///< step beyond what the velocity/acceleration limits allow
  PoseNonFinite,       ///< NaN or infinite (or "not available") in a pose
  PoseOutOfWorkspace,  ///< pose outside the configured workspace
  PoseStale,           ///< no usable pose for the configured number of cycles
  StartRejected,       ///< first pose too far from the actual pose or too fast; value = distance [m]
  TargetUnreachable,   ///< index = chain
  TargetSingular,      ///< index = chain
  JointLimit,          ///< index = joint, value = q [rad]
  VelocityLimit,       ///< index = joint, value = qd [rad/s]
  TorqueLimit,         ///< index = joint, value = tau [N m]
  PositionStepLimit,   ///< index = joint: setpoint step clamped to qd_max * period
  NonFiniteOutput,     ///< index = joint: a computed setpoint was not finite
  ActualStateInvalid,  ///< FK/IK of the measured q failed (computed torque)
  DriveFault,          ///< index = drive
  HeartbeatLost,       ///< index = drive
  FeedbackLost,        ///< index = drive
  EnableTimeout,       ///< index = first drive not in operation enabled
  BootTimeout,
  StopComplete,        ///< controlled stop reached zero speed
  StopFallback,        ///< stop path left the workspace: drives quick stop
  TrajectoryEnd,       ///< the trajectory source has no more samples
  BadPayload,          ///< rejected payload value (set from outside)
  BootFailed,          ///< a drive failed its boot (the master names it); nothing was started
};

const char* event_name(EventCode c);

struct Event {
  EventCode code;
  std::int8_t index = -1;  ///< joint, drive or chain concerned, -1 if none
  double value = 0.0;
};

/// Fixed-capacity list filled by one cycle; overflow is counted, never allocated.
struct EventList {
  static constexpr std::size_t kCapacity = 24;
  std::array<Event, kCapacity> items{};
  std::size_t size = 0;
  std::uint32_t dropped = 0;

  void clear() {
    size = 0;
    dropped = 0;
  }
  void push(EventCode c, int index = -1, double value = 0.0) {
    if (size < kCapacity)
      items[size++] = Event{c, static_cast<std::int8_t>(index), value};
    else
      ++dropped;
  }
  [[nodiscard]] bool contains(EventCode c) const {
    for (std::size_t i = 0; i < size; ++i)
      if (items[i].code == c) return true;
    return false;
  }
};

}  // namespace delta::control
