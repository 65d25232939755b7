#pragma once
// The standard pick-and-place cycle of delta robots: 25 mm up, 305 mm across, 25 mm down,
// a dwell, and the same way back, a dwell; repeated without end. Pure, no allocation.
//
// Shape (one move, pick -> place, duration t_m = lift_time + across_time):
//   every motion is the seventh-order rest-to-rest polynomial
//     s(u) = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7,  u in [0, 1] (s = 0 before, 1 after),
//     s'  = 140 u^3 (1 - u)^3,  s'' = 420 u^2 (1 - u)^2 (1 - 2u),
//   which starts and ends with zero velocity, acceleration and jerk (the jerk is
//   continuous everywhere, so the cycle has no jerk step for the node's constant-jerk
//   advance to trip over). Its peaks: |s'| = 35/16 = 2.1875 at u = 1/2 and
//   |s''| = 7.5132 at u = 1/2 -+ sqrt(5)/10.
//   - lift:    z = z_c + height s(t / lift_time),                      t in [0, lift_time]
//   - across:  the horizontal position runs from the pick to the place point,
//              d(t) = width s((t - lift_time/2) / across_time): it starts when the lift
//              is half done, so the path's corners are rounded, never stopped at;
//   - lower:   z -= height s((t - across_time) / lift_time), starting half a lift before
//              the across move ends and ending at t_m.
//   The way back is the same motion from the place to the pick point.
//   Cycle: [move pick->place][dwell][move place->pick][dwell], 2 (t_m + dwell).
// Defaults: lift 50 ms, across 100 ms, dwell 50 ms: a 0.4 s cycle (150 cycles a minute);
// peak speed 2.1875 * 0.305 / 0.1 = 6.67 m/s, peak acceleration 7.5132 * 0.305 / 0.1^2 =
// 229 m/s^2 across (1.09 m/s and 75 m/s^2 vertically): the order of the report's test
// trajectory (50)-(52), 7.86 m/s and 244 m/s^2.
//
// Frame and units: the base frame (z up, the robot below z = 0), SI (m, s, rad). The pick
// point is center - width/2 e and the place point center + width/2 e with
// e = (cos direction, sin direction, 0); both at center's z, lifted to z + height between.
// phi stays 0.
#include "delta/model/trajectory.hpp"

namespace delta::model {

struct PickPlaceShape {
  Vec3 center{0.0, 0.0, -0.78};  ///< midpoint between pick and place, at their height [m]
  double direction_deg = 0.0;    ///< direction of the across move in the base plane [deg]
  double width = 0.305;          ///< pick to place [m]
  double height = 0.025;         ///< lift [m]
  double lift_time = 0.05;       ///< each vertical motion [s]
  double across_time = 0.1;      ///< the horizontal motion [s]
  double dwell = 0.05;           ///< at the pick and at the place point [s]
};

/// nullptr if the shape is usable, else a static reason: finite values, width and height
/// >= 0, lift_time and across_time > 0, across_time >= lift_time (the lift is complete
/// before the lowering starts), dwell >= 0.
const char* validate(const PickPlaceShape& s) noexcept;

/// One move plus its dwell [s]; the cycle is twice this.
double pick_place_half_cycle(const PickPlaceShape& s) noexcept;

/// The cycle at time t [s] (periodic; t < 0 gives the start, at rest at the pick point).
CartesianSample pick_place(const PickPlaceShape& s, double t) noexcept;

/// Peak speed [m/s] and acceleration [m/s^2] of the path, sampled finely (load time).
struct PathPeaks {
  double speed = 0.0, acceleration = 0.0;
};
PathPeaks pick_place_peaks(const PickPlaceShape& s) noexcept;

}  // namespace delta::model
