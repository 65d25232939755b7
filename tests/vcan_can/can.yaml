# The node's configuration for the CANopen scenarios on vcan (tests/vcan_can/*.sh): the
# report's robot, four simulated drives (delta-simdrive --node-config, inertia plant,
# joints start at q = 0), the node as SYNC producer at 250 Hz, pose input from a file
# written by the scenario (scenario.sh: a 1 Hz swing from rest at the pose of q = 0).
# scenario.sh edits the lines marked "per scenario". Time-outs are generous where an
# emulated guest is slow, exact where a scenario measures them.
robot:
  geometry:
    r_a: 0.200
    r_b: 0.045
    l_a: 0.350
    l_b: 0.8899
    theta_deg: [0, 120, 240]
    l_TP: 0.030
    l_TO: 0.0
  inertia:
    m_P: 0.13107
    payload: 0.0
    m_BC: 0.071477
    Theta_BC: 0.0065928
    m_T: 0.42140
    Theta_T: 0.020445
    Theta_Tphi: 0.0007144
    m_AB: 0.9109892
    l_AB: 0.1069968
    Theta_motor: 0.0
  gravity: 9.81
bus:
  interface: vcan0
  fd: false                  # per scenario
  bitrate: 1000000
  data_bitrate: 0            # per scenario
  sync: producer
  period_us: 4000            # per scenario
  heartbeat_ms: 100          # the node's heartbeat; the drives quick-stop 250 ms after it stops
  boot_timeout_ms: 5000
  sdo_timeout_ms: 200
  enable_timeout_ms: 5000
drives:                      # heartbeat 50 ms, lost after 250 ms; the drives watch the node for 250 ms (scenario.sh sets the time-outs per scenario);
                             # crank1 gets its axis name 0x2010 (a vendor object of the simulated drives) by a segmented SDO write;
                             # every drive is checked against the simulated drives' EDS at start (scenario.sh makes the path absolute)
  - {name: crank1, node_id: 1, gear_ratio: 10.0, torque_limit: 60.0, heartbeat_ms: 50, heartbeat_timeout_ms: 250, consumer_heartbeat_ms: 250,
     sdo: [{object: "0x2010:0", string: "crank1 left arm"}], eds: ../../config/eds/delta-sim-drive.eds}
  - {name: crank2, node_id: 2, gear_ratio: 10.0, torque_limit: 60.0, heartbeat_ms: 50, heartbeat_timeout_ms: 250, consumer_heartbeat_ms: 250, eds: ../../config/eds/delta-sim-drive.eds}
  - {name: crank3, node_id: 3, gear_ratio: 10.0, torque_limit: 60.0, heartbeat_ms: 50, heartbeat_timeout_ms: 250, consumer_heartbeat_ms: 250, eds: ../../config/eds/delta-sim-drive.eds}
  - {name: phi, node_id: 4, gear_ratio: 10.0, torque_limit: 5.0, heartbeat_ms: 50, heartbeat_timeout_ms: 250, consumer_heartbeat_ms: 250, eds: ../../config/eds/delta-sim-drive.eds}
control:
  mode: csp_torque           # per scenario
  start:
    position_tolerance: 0.002
    speed_max: 0.1
  monitor:
    late_us: 100000
  feedback_timeout_cycles: 25  # 100 ms: an emulated guest may stall a few cycles
  boot_timeout_ms: 8000
  enable_timeout_ms: 6000
limits:
  velocity: [40.0, 40.0, 40.0, 60.0]
  torque: [150.0, 150.0, 150.0, 5.0]
  reaction: saturate
pose_input:
  source: file
  file: swing.csv            # per scenario (the working directory's)
logging:
  level: info
rt:
  priority: 0
  lock_memory: false
  stack_prefault_kib: 64
  heap_prefault_kib: 0
