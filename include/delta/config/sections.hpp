#pragma once
// Names of the top-level sections a delta-ct configuration file may contain.
//
// A reader that needs only some sections (e.g. delta-model reads robot and model)
// still refuses any top-level key not listed here, so a typo such as "robto:" is an
// error rather than a silently ignored section. A layer that adds a section adds its
// name to this list (one line) and reads the section with the helpers of yaml.hpp.
#include <array>
#include <string_view>

namespace delta::config {

inline constexpr std::array<std::string_view, 11> kTopLevelSections = {
    "robot",       // geometry, inertia, gravity           (config/robot.hpp)
    "model",       // reduction level                       (config/robot.hpp)
    "bus",         // CAN interface, SYNC, bit rates
    "drives",      // one entry per servo drive
    "control",     // cycle rate, control law
    "limits",      // joint and torque limits
    "pose_input",  // where the Cartesian poses come from
    "logging",
    "telemetry",
    "status",      // status socket of the daemon           (node/config.hpp)
    "rt",          // real-time scheduling and memory       (node/config.hpp)
};

}  // namespace delta::config
