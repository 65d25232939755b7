#pragma once
// The node's configuration: one YAML file (config/delta.yaml documents every key with
// its unit and default) read into the structs the layers below take.
//
//   robot, model   -> config::RobotConfig (the config layer's own reader)
//   bus, drives    -> canopen::MasterConfig (exactly four drives: cranks 1..3, then phi)
//   control, limits-> control::ControllerConfig
//   pose_input     -> PoseInputConfig
//   logging, telemetry, status, rt -> the daemon's side settings
//
// Every error is a config::ConfigError with a one-line "FILE:LINE: KEY: reason"
// message: unknown keys, a missing or short drives list, duplicate node ids, drive
// modes that do not fit the control mode, and a bus load above the ceiling (the message
// gives the load figure from canopen::bus_load) are all refused here, before anything
// starts. Load time only: allocates and throws.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "delta/canopen/dictionary.hpp"
#include "delta/canopen/master.hpp"
#include "delta/config/robot.hpp"
#include "delta/config/yaml.hpp"
#include "delta/control/controller.hpp"
#include "delta/control/pose_frames.hpp"
#include "delta/model/pick_place.hpp"
#include "delta/rt/setup.hpp"

namespace delta::node {

inline constexpr std::size_t kDriveCount = control::kDrives;  ///< 3 cranks + the fourth axis

enum class PoseInputKind : std::uint8_t { Bus, File, TestTrajectory, PickPlace };
const char* pose_input_name(PoseInputKind k);

struct PoseInputConfig {
  PoseInputKind source = PoseInputKind::TestTrajectory;
  control::PoseFrameLayout layout{};  ///< bus: base identifier and classic / FD frames
  std::string file;                   ///< file: trajectory CSV (config/trajectory_csv.hpp)
  double t0 = 0.0;                    ///< test_trajectory, pick_place: start time in it [s]
  double duration = model::kTestTrajectoryDuration;  ///< test_trajectory, pick_place: length [s]
  model::PickPlaceShape pick_place{};  ///< pick_place: the cycle (model/pick_place.hpp)
};

enum class LogLevelName : std::uint8_t { Trace, Debug, Info, Warn, Error, Critical };

struct TelemetryConfig {
  std::string path;              ///< CSV file; empty = no telemetry
  std::uint32_t decimation = 1;  ///< record every n-th cycle
  std::uint32_t capacity = 8192; ///< records buffered between the cycle and the writer
};

struct StatusConfig {
  std::string socket;      ///< unix socket path; empty = no status socket
  std::string state_file;  ///< how the last run ended (start policy); empty = $STATE_DIRECTORY/deltactd.state or none
};

/// Whether the daemon starts the robot at launch (control.start_on_launch).
enum class StartPolicy : std::uint8_t {
  Always,          ///< at every launch, also after a crash
  AfterCleanExit,  ///< unless the last run did not end cleanly (then wait for deltactl start)
  Never,           ///< always wait for deltactl start
};
const char* start_policy_name(StartPolicy p);

struct NodeConfig {
  std::string file;
  config::RobotConfig robot;
  canopen::MasterConfig master;          ///< bus and the four drives
  std::string interface = "can0";        ///< SocketCAN interface
  std::array<std::string, kDriveCount> drive_names{};
  std::array<bool, kDriveCount> max_torque_given{};  ///< drives[].max_torque written (else limits.torque)
  /// drives[].eds: the path as resolved (relative to the configuration's folder), the
  /// dictionary read from it (nullptr: none), and the line of the key for messages.
  std::array<std::string, kDriveCount> eds_path{};
  std::array<std::shared_ptr<const canopen::Dictionary>, kDriveCount> eds{};
  std::array<int, kDriveCount> eds_line{};
  control::ControllerConfig control;
  PoseInputConfig pose;
  LogLevelName log_level = LogLevelName::Info;
  TelemetryConfig telemetry;
  StatusConfig status;
  StartPolicy start_on_launch = StartPolicy::AfterCleanExit;
  rt::RtConfig rt;
};

/// Reads and validates a whole document (throws config::ConfigError). With `check_eds`
/// (the default) every drive with drives[].eds is checked against it (canopen/eds_check.hpp):
/// the first finding is refused as "FILE:LINE: drives[i].eds: EDS:LINE: object: reason".
NodeConfig read_node_config(const config::Node& root, bool check_eds = true);
/// load_file(path) + read_node_config.
NodeConfig load_node_config(const std::string& path, bool check_eds = true);
/// The boot sequence of drive i as the master will run it (canopen/boot.hpp).
canopen::BootPlan boot_plan(const NodeConfig& c, std::size_t i);

/// Re-checks the bus load of `c.master` (e.g. after a command-line override) and throws
/// a ConfigError naming `bus` with the figure if it exceeds the ceiling.
void check_bus_load(const NodeConfig& c);

}  // namespace delta::node
