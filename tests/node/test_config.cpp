// Node configuration: the shipped config/delta.yaml loads, and each bad case is refused
// with a one-line FILE:LINE: KEY message (unknown key, missing drives, duplicate node
// id, a mode that does not fit, an infeasible bus load with its figure).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "config_test_util.hpp"
#include "delta/node/config.hpp"

using namespace delta;
using node::NodeConfig;

using namespace delta::node::test;

TEST(NodeConfig, ShippedFileLoads) {
  const NodeConfig c = node::load_node_config(DELTA_CONFIG_YAML);
  EXPECT_EQ(c.interface, "can0");
  EXPECT_EQ(c.master.drive_count, 4u);
  EXPECT_TRUE(c.master.sync_producer);
  EXPECT_EQ(c.master.cycle_period_ns, 4'000'000);
  EXPECT_DOUBLE_EQ(c.control.period, 4e-3);
  EXPECT_EQ(c.control.mode, control::ControlMode::CspTorque);
  EXPECT_EQ(c.pose.source, node::PoseInputKind::TestTrajectory);
  EXPECT_EQ(c.pose.layout.base_id, 0x1F0u);
  EXPECT_EQ(c.drive_names[0], "crank1");
  EXPECT_EQ(c.drive_names[3], "phi");
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(c.master.drives[i].node_id, i + 1);
    EXPECT_EQ(c.master.drives[i].mode, canopen::cia402::kModeCsp);
    EXPECT_DOUBLE_EQ(c.master.drives[i].scaling.gear_ratio, 10.0);
    EXPECT_DOUBLE_EQ(c.master.drives[i].scaling.rated_torque_mNm, 0.0);  // read at boot
  }
  EXPECT_DOUBLE_EQ(c.master.drives[3].scaling.torque_limit_Nm, 5.0);
  EXPECT_EQ(control::validate(c.control), nullptr);
  EXPECT_LT(canopen::bus_load(c.master).load, c.master.bus_load_ceiling);
}

TEST(NodeConfig, DefaultsWithDrivesOnly) {
  const NodeConfig c = parse(kDrives);
  EXPECT_EQ(c.master.cycle_period_ns, 4'000'000);
  EXPECT_EQ(c.master.bus_load_ceiling, 0.8);
  EXPECT_EQ(c.log_level, node::LogLevelName::Info);
  EXPECT_TRUE(c.telemetry.path.empty());
  EXPECT_EQ(c.rt.priority, 80);
  // time-outs in cycles: (3000 + 2000) ms and (1000 + 500) ms at 4 ms
  EXPECT_EQ(c.control.boot_timeout_cycles, 1250u);
  EXPECT_EQ(c.control.enable_timeout_cycles, 375u);
}

TEST(NodeConfig, CstModeGivesCstDrivesAndGains) {
  const NodeConfig c = parse(std::string(kDrives) +
                             "control:\n  mode: cst_computed_torque\n"
                             "  computed_torque: {kp: [1, 2, 3, 4], kd: [5, 6, 7, 8]}\n"
                             "rt: {priority: 0, cpus: \"0\"}\n"
                             "bus: {period_us: 3000, fd: true, data_bitrate: 5000000}\n");
  EXPECT_EQ(c.control.mode, control::ControlMode::CstComputedTorque);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(c.master.drives[i].mode, canopen::cia402::kModeCst);
  EXPECT_EQ(c.control.ct.kp[2], 3.0);
  EXPECT_EQ(c.control.ct.kd[3], 8.0);
  EXPECT_EQ(c.rt.priority, 0);
  ASSERT_EQ(c.rt.cpus.size(), 1u);
  EXPECT_TRUE(c.master.fd);
  EXPECT_TRUE(c.master.drives[0].rpdo[0].map.fd);
  EXPECT_DOUBLE_EQ(c.control.period, 3e-3);
}

TEST(NodeConfig, UnknownKeyIsRefusedWithItsLine) {
  const std::string part = std::string(kDrives) + "bus:\n  interface: vcan0\n  sync_period: 2000\n";
  const std::string msg = error_of(part);
  const int line = line_of(robot_part() + part, "sync_period");
  EXPECT_NE(msg.find("test.yaml:" + std::to_string(line) + ": bus.sync_period"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  // in a drive entry too
  const std::string m2 = error_of(
      "drives:\n  - {node_id: 1, gearratio: 10}\n  - {node_id: 2}\n  - {node_id: 3}\n  - {node_id: 4}\n");
  EXPECT_NE(m2.find("drives[0].gearratio"), std::string::npos) << m2;
  // and an unknown section
  EXPECT_NE(error_of(std::string(kDrives) + "buss: {}\n").find("buss"), std::string::npos);
}

TEST(NodeConfig, MissingDrivesAreRefused) {
  const std::string none = error_of("bus: {interface: vcan0}\n");
  EXPECT_NE(none.find("drives: missing"), std::string::npos) << none;
  const std::string three = error_of("drives:\n  - {node_id: 1}\n  - {node_id: 2}\n  - {node_id: 3}\n");
  EXPECT_NE(three.find("drives: got 3 entries (expected a list of 4 drives"), std::string::npos) << three;
  const std::string no_id = error_of("drives:\n  - {node_id: 1}\n  - {node_id: 2}\n  - {name: x}\n  - {node_id: 4}\n");
  EXPECT_NE(no_id.find("drives[2].node_id"), std::string::npos) << no_id;
}

TEST(NodeConfig, DuplicateNodeIdIsRefused) {
  const std::string part = "drives:\n  - {node_id: 1}\n  - {node_id: 2}\n  - {node_id: 2}\n  - {node_id: 4}\n";
  const std::string msg = error_of(part);
  const int line = line_of(robot_part() + part, "  - {node_id: 2}\n  - {node_id: 4}") ;
  EXPECT_NE(msg.find("test.yaml:" + std::to_string(line) + ": drives[2].node_id: 2 used by another drive"),
            std::string::npos)
      << msg;
  const std::string master = error_of(std::string(kDrives) + "bus: {master_node_id: 3}\n");
  EXPECT_NE(master.find("drives[2].node_id: 3 is the master's own node id"), std::string::npos) << master;
}

TEST(NodeConfig, DriveModeMustFitTheControlMode) {
  const std::string msg = error_of(
      "control: {mode: cst_pd}\n"
      "drives:\n  - {node_id: 1, mode: csp}\n  - {node_id: 2}\n  - {node_id: 3}\n  - {node_id: 4}\n");
  EXPECT_NE(msg.find("drives[0].mode: 'csp' does not fit control.mode"), std::string::npos) << msg;
}

TEST(NodeConfig, InfeasibleBusLoadIsRefusedWithTheFigure) {
  // Four CSP drives with velocity and torque offsets: 1901.5 us of 2000 us on classic
  // CAN at 1 Mbit/s (worst-case stuffing), above the 80 % ceiling.
  const std::string part = std::string(kDrives) + "bus: {period_us: 2000}\n";
  const std::string msg = error_of(part);
  const int line = line_of(robot_part() + part, "bus: {period_us");
  EXPECT_NE(msg.find("test.yaml:" + std::to_string(line) + ": bus: bus load 95.1 % (1901.5 us of the 2000.0 us cycle) "
                     "exceeds the ceiling of 80.0 %"),
            std::string::npos)
      << msg;
  // The same figure from the budget code itself.
  canopen::MasterConfig m;
  m.cycle_period_ns = 2'000'000;
  m.drive_count = 4;
  for (std::size_t i = 0; i < 4; ++i)
    m.drives[i] = canopen::default_drive_config(static_cast<std::uint8_t>(i + 1), canopen::cia402::kModeCsp);
  EXPECT_NEAR(canopen::bus_load(m).busy_s, 1901.5e-6, 0.05e-6);
  // A higher ceiling lets it through; CAN FD at 5 Mbit/s too.
  EXPECT_NO_THROW(parse(std::string(kDrives) + "bus: {period_us: 2000, bus_load_ceiling: 0.99}\n"));
  EXPECT_NO_THROW(parse(std::string(kDrives) + "bus: {period_us: 2000, fd: true, data_bitrate: 5000000}\n"));
  // Pose frames from the interpolator count too.
  const std::string with_pose = error_of(std::string(kDrives) + "bus: {period_us: 3000}\npose_input: {source: bus}\n");
  EXPECT_NE(with_pose.find("bus load"), std::string::npos) << with_pose;
}

TEST(NodeConfig, BadValuesNameTheirKey) {
  EXPECT_NE(error_of(std::string(kDrives) + "bus: {sync: master}\n").find("bus.sync: unknown value 'master'"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kDrives) + "control: {mode: fig3}\n").find("control.mode"), std::string::npos);
  EXPECT_NE(error_of(std::string(kDrives) + "limits: {reaction: brake}\n").find("limits.reaction"), std::string::npos);
  EXPECT_NE(error_of(std::string(kDrives) + "pose_input: {source: file}\n").find("pose_input.file: missing"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kDrives) + "pose_input: {source: bus, base_id: 0x181}\n").find("pose_input.base_id"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kDrives) + "rt: {cpus: \"0-x\"}\n").find("rt.cpus"), std::string::npos);
  EXPECT_NE(error_of("drives:\n  - {node_id: 1, direction: 0}\n  - {node_id: 2}\n  - {node_id: 3}\n  - {node_id: 4}\n")
                .find("drives[0].direction"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kDrives) + "limits: {joint: {q_min: [1, 0, 0, 0], q_max: [0, 1, 1, 1]}}\n")
                .find("limits.joint.q_max"),
            std::string::npos);
}

TEST(NodeConfig, DelayCompensationKeys) {
  const NodeConfig d = parse(kDrives);
  EXPECT_TRUE(d.control.delay_compensation);
  EXPECT_EQ(d.control.feedback_age_cycles, 1u);
  EXPECT_EQ(d.control.setpoint_lead_cycles, 1u);
  EXPECT_LT(d.control.ct.kp[0], 0.0) << "gains not given are derived from the loop delay";
  const NodeConfig c = parse(std::string(kDrives) +
                             "control: {delay_compensation: false, feedback_age_cycles: 2, setpoint_lead_cycles: 3}\n");
  EXPECT_FALSE(c.control.delay_compensation);
  EXPECT_EQ(c.control.feedback_age_cycles, 2u);
  EXPECT_EQ(c.control.setpoint_lead_cycles, 3u);
  EXPECT_NE(error_of(std::string(kDrives) + "control: {setpoint_lead_cycles: 0}\n").find("control.setpoint_lead_cycles"),
            std::string::npos);
}

TEST(NodeConfig, PayloadEstimationKeys) {
  const NodeConfig d = parse(kDrives);
  EXPECT_EQ(d.control.payload_estimation.mode, control::PayloadEstimation::Off);
  EXPECT_EQ(d.control.payload_estimation.time_constant, 0.1);
  const NodeConfig c = parse(std::string(kDrives) +
                             "control: {payload_estimation: adapt, max_payload: 2,\n"
                             "          payload_estimator: {time_constant: 0.05, min_information: 4, min_speed: 0.2}}\n");
  EXPECT_EQ(c.control.payload_estimation.mode, control::PayloadEstimation::Adapt);
  EXPECT_EQ(c.control.payload_estimation.time_constant, 0.05);
  EXPECT_EQ(c.control.payload_estimation.min_information, 4.0);
  EXPECT_EQ(c.control.payload_estimation.min_speed, 0.2);
  EXPECT_EQ(parse(std::string(kDrives) + "control: {payload_estimation: report}\n").control.payload_estimation.mode,
            control::PayloadEstimation::Report);
  const std::string part = std::string(kDrives) + "control:\n  mode: csp_torque\n  payload_estimation: sometimes\n";
  const std::string e = error_of(part);
  EXPECT_EQ(e.rfind("test.yaml:" + std::to_string(line_of(robot_part() + part, "payload_estimation:")) +
                        ": control.payload_estimation: unknown value 'sometimes'", 0), 0u) << e;
  EXPECT_NE(error_of(std::string(kDrives) + "control: {payload_estimator: {time_constant: 0}}\n")
                .find("control.payload_estimator.time_constant"),
            std::string::npos);
}

TEST(NodeConfig, PickPlaceSourceAndItsShape) {
  const NodeConfig d = parse(std::string(kDrives) + "pose_input: {source: pick_place}\n");
  EXPECT_EQ(d.pose.source, node::PoseInputKind::PickPlace);
  EXPECT_DOUBLE_EQ(d.pose.pick_place.width, 0.305);
  EXPECT_DOUBLE_EQ(d.pose.pick_place.height, 0.025);
  const NodeConfig c = parse(std::string(kDrives) +
                             "pose_input:\n  source: pick_place\n  pick_place: {center: [0.1, 0, -0.9], direction_deg: 45,"
                             " width: 0.2, height: 0.05, lift_time: 0.08, across_time: 0.12, dwell: 0.1}\n");
  EXPECT_DOUBLE_EQ(c.pose.pick_place.center.x(), 0.1);
  EXPECT_DOUBLE_EQ(c.pose.pick_place.direction_deg, 45.0);
  EXPECT_DOUBLE_EQ(c.pose.pick_place.lift_time, 0.08);
  EXPECT_DOUBLE_EQ(c.pose.pick_place.dwell, 0.1);
  EXPECT_STREQ(node::pose_input_name(c.pose.source), "pick_place");
  const std::string bad = std::string(kDrives) + "pose_input:\n  pick_place: {lift_time: 0.2}\n";
  const std::string e = error_of(bad);
  EXPECT_NE(e.find("test.yaml:" + std::to_string(line_of(robot_part() + bad, "pick_place:")) +
                   ": pose_input.pick_place.across_time: across_time must be >= lift_time"),
            std::string::npos)
      << e;
  EXPECT_NE(error_of(std::string(kDrives) + "pose_input: {pick_place: {speed: 3}}\n").find("pose_input.pick_place"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kDrives) + "pose_input: {pick_place: {width: -1}}\n").find("pose_input.pick_place.width"),
            std::string::npos);
}
