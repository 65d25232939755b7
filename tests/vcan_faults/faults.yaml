# The fault scenarios' node configuration (tests/vcan_faults/scenario.sh): config/delta.yaml
# with the node as SYNC consumer behind delta-sync (lock-step: a loaded TCG guest cannot
# hold a 4 ms real-time cycle), generous SDO / boot / enable time-outs, heartbeat time-outs
# of 1 s both ways (drives watching the node, the node watching the drives), the pose input
# from a trajectory file (TRAJECTORY is replaced), SCHED_OTHER without mlockall.
# delta-ct configuration.
# SI units throughout: m, kg, kg m^2, s, rad; keys ending in _deg are in degrees.
# Frame: base plane at z = 0, z up, the robot hangs below; crank angle q > 0 = crank down.
# Keys may be written in block or flow style. Unknown keys are refused.
# "required" keys have no default; the value given here is the report's (Annex D,
# geometry from the errata).

robot:
  geometry:
    r_a: 0.200               # [m] base centre to drive axis; required, > 0
    r_b: 0.045               # [m] platform centre to rod joint; required, >= 0
    l_a: 0.350               # [m] crank length; required, > 0
    l_b: 0.8899              # [m] rod (parallelogram) length; required, > 0, must reach the axis
    theta_deg: [0, 120, 240] # [deg] directions of the three drive axes in the base plane;
                             #   required, 3 values in [-360, 360], pairwise >= 1 deg apart
    l_TP: 0.030              # [m] telescopic joint above the platform point; required
    l_TO: 0.0                # [m] telescopic joint height at the base; required
  inertia:
    m_P: 0.13107             # [kg] platform equivalent mass, without payload; required, >= 0
    payload: 0.0             # [kg] payload mass; default 0, >= 0
    m_BC: 0.071477           # [kg] one rod of a parallelogram (a chain has two); required, >= 0
    Theta_BC: 0.0065928      # [kg m^2] one rod's inertia about its centre; required, >= 0,
                             #   4 Theta_BC / l_b^2 <= m_BC
    m_T: 0.42140             # [kg] telescopic shaft mass; required, >= 0
    Theta_T: 0.020445        # [kg m^2] telescopic shaft inertia; required, >= 0
    Theta_Tphi: 0.0007144    # [kg m^2] fourth axis inertia about its own axis; required, >= 0
    m_AB: 0.9109892          # [kg] crank equivalent mass; required, >= 0
    l_AB: 0.1069968          # [m] crank centre of mass from the drive axis; required, >= 0
    Theta_motor: 0.0         # [kg m^2] reflected motor inertia added to the crank; default 0, >= 0
  gravity: 9.81              # [m/s^2] acting along -z; default 9.81, >= 0

model:
  reduction: 0               # inverse dynamic model level; default 0:
                             #   0 full, 1 without telescopic shaft, 2 without rod mass m_BC1,
                             #   3 both (1 and 2). delta-model --reduction overrides it.

# ---- the controller node (deltactd) -------------------------------------------------
# Times in ms or us as the key says; torques at the joint (after the gear) in N m unless
# the key says mN m (motor side, as CiA 402 0x6076). Every key is optional unless marked.

bus:
  interface: can0            # SocketCAN interface; default can0; deltactd --iface overrides
  fd: false                  # false classic CAN, true CAN FD (interface MTU 72); default false
  bitrate: 1000000           # [bit/s] nominal (arbitration) rate, for the bus-load budget; default 1000000
  data_bitrate: 0            # [bit/s] CAN FD data-phase rate; 0 = the nominal rate; default 0
  sync: consumer             # producer: the node sends SYNC every period; consumer: an
                             #   external SYNC (e.g. delta-replay) starts each cycle; default producer
  period_us: 4000            # [us] SYNC and control period, 100..100000; default 4000. With the
                             #   default PDOs four CSP drives need 1.9 ms of a classic 1 Mbit/s
                             #   bus per cycle (delta-busload): 250 Hz fits, 500 Hz needs CAN FD
  master_node_id: 127        # the node's own CANopen id (its heartbeat), 1..127; default 127
  heartbeat_ms: 100          # [ms] the node's heartbeat period; 0 = off; default 100
  boot_timeout_ms: 10000     # [ms] per drive: boot-up and operational wait; default 3000
  sdo_timeout_ms: 1000        # [ms] per SDO transfer; default 100
  enable_timeout_ms: 10000   # [ms] to reach operation enabled; default 1000
  bus_load_ceiling: 0.8      # fraction of the bus time per cycle (worst-case bit stuffing)
                             #   above which the configuration is refused at start; (0, 1]; default 0.8

drives:                      # required: exactly 4 entries, in this order: crank 1, 2, 3, fourth axis
  - name: crank1             # label in status and logs; default crank1, crank2, crank3, phi
    node_id: 1               # CANopen node id, 1..127, unique; required
    mode: csp                # csp | cst; default: csp for csp_* control modes, cst for cst_*;
                             #   must agree with control.mode
    gear_ratio: 10.0         # motor revolutions per joint revolution, > 0; default 1
    counts_per_rev: 131072   # encoder counts per MOTOR revolution, > 0; default 131072
    direction: 1             # +1 or -1: sign between joint angle (q > 0 crank down) and counts; default 1
    zero_offset: 0.0         # [rad] joint angle at which the encoder reads 0; default 0
    # rated_torque: 3200     # [mN m] motor rated torque (0x6076); absent or 0 = read from the drive at boot
    torque_offset_reference: 0  # [mN m] reference of the 0x60B2 torque offset; 0 = the rated torque; default 0
    torque_limit: 60.0       # [N m] joint-side limit on commanded torque; 0 = rated x gear; default 0
    velocity_units_per_count_s: 1.0  # drive velocity units per count/s; default 1
    heartbeat_ms: 100        # [ms] drive's producer heartbeat (0x1017); 0 = off; default 100
    consumer_heartbeat_ms: 1000 # [ms] drive's watch of the node's heartbeat (0x1016:1); 0 = off; default 300
    heartbeat_timeout_ms: 1000 # [ms] node's time-out on the drive's heartbeat; 0 = 2 x heartbeat_ms; default 0
    reset_communication: true  # NMT reset communication at boot; default true
    vendor_id: 0             # expected 0x1018:1 (decimal or "0x..."); 0 = accept any; default 0
    product_code: 0          # expected 0x1018:2; 0 = accept any; default 0
  - {name: crank2, node_id: 2, gear_ratio: 10.0, torque_limit: 60.0, consumer_heartbeat_ms: 1000, heartbeat_timeout_ms: 1000}
  - {name: crank3, node_id: 3, gear_ratio: 10.0, torque_limit: 60.0, consumer_heartbeat_ms: 1000, heartbeat_timeout_ms: 1000}
  - {name: phi, node_id: 4, gear_ratio: 10.0, torque_limit: 5.0, consumer_heartbeat_ms: 1000, heartbeat_timeout_ms: 1000}

control:
  mode: csp_torque           # csp_none (report Fig. 1: position only) | csp_velocity (Fig. 2:
                             #   + velocity offset) | csp_torque (Fig. 3: + computed-torque
                             #   feedforward as torque offset) | cst_pd (node closes the loop:
                             #   tau_ff + Kp e + Kd e') | cst_computed_torque (tau = M(q)(qdd_d +
                             #   Kd e' + Kp e) + h); default csp_torque. model.reduction applies.
  payload: 0.0               # [kg] the model's payload belief at start; default robot.inertia.payload;
                             #   deltactl payload KG changes it at run time
  max_payload: 20.0          # [kg] larger payload values are refused; default 20
  # Gains: by default derived from the loop delay (bandwidth w = 1 / (6 tau_d), critically
  # damped; include/delta/control/control_law.hpp). Give them only to override:
  # pd:                      # cst_pd gains per joint (cranks 1..3, phi)
  #   kp: [4000, 4000, 4000, 20]   # [N m/rad], >= 0
  #   kd: [60, 60, 60, 0.3]        # [N m s/rad], >= 0
  # computed_torque:         # cst_computed_torque gains (acceleration level)
  #   kp: [10000, 10000, 10000, 10000]  # [1/s^2], >= 0
  #   kd: [200, 200, 200, 200]          # [1/s], >= 0
  delay_compensation: true   # predict the measured state to the instant the setpoint acts and
                             #   take feedforward at the middle of the hold; default true
  feedback_age_cycles: 1     # feedback read in cycle k was sampled at SYNC k - this, 0..4; default 1
  setpoint_lead_cycles: 1    # a setpoint computed in cycle k acts at SYNC k + this, 1..4; default 1
  stop:                      # controlled stop along the path
    decel: 250.0             # [m/s^2] > 0; default 250
    phi_decel: 500.0         # [rad/s^2] > 0; default 500
    stale_cycles: 3          # cycles without a usable pose before stopping, 1..1000; default 3
  start:                     # the first pose must be where the robot is
    position_tolerance: 0.002  # [m] > 0; default 0.002
    phi_tolerance: 0.02      # [rad] > 0; default 0.02
    speed_max: 10.0          # [m/s] first pose's speed, > 0; default 0.1 (the test trajectory
                             #   starts at 7.85 m/s, hence 10 here)
  monitor:                   # pose stream checks (jumps, lateness)
    v_max: 10.0              # [m/s] > 0; default 10
    a_max: 300.0             # [m/s^2] > 0; default 300
    phid_max: 60.0           # [rad/s] > 0; default 60
    phidd_max: 2000.0        # [rad/s^2] > 0; default 2000
    position_tolerance: 1.0e-6  # [m, rad] slack for quantisation; default 1e-6
    velocity_tolerance: 2.0e-3  # [m/s, rad/s]; default 2e-3
    late_us: 500             # [us] a pose set received later than this after SYNC is late; default 500
  feedback_timeout_cycles: 3 # cycles without fresh feedback from a drive -> disable all; default 3
  # boot_timeout_ms: 0       # [ms] drives not booted -> fault; 0/absent = bus.boot_timeout_ms + 2000
  # enable_timeout_ms: 0     # [ms] not enabled -> fault; 0/absent = bus.enable_timeout_ms + 500

limits:
  workspace:                 # platform point: box intersected with a vertical cylinder
    box_min: [-0.40, -0.40, -1.10]  # [m]; default as shown
    box_max: [0.40, 0.40, -0.45]    # [m]; default as shown
    radius: 0.40             # [m] sqrt(x^2 + y^2) <= radius; default 0.40
    phi_min: -100.0          # [rad]; default -100
    phi_max: 100.0           # [rad]; default 100
  joint:
    q_min: [-0.90, -0.90, -0.90, -100.0]  # [rad]; default as shown
    q_max: [1.40, 1.40, 1.40, 100.0]      # [rad]; default as shown
  velocity: [40.0, 40.0, 40.0, 60.0]      # [rad/s] |qd| per joint, > 0; default as shown
  torque: [150.0, 150.0, 150.0, 5.0]      # [N m] |tau| per joint, > 0; default as shown
  reaction: saturate         # saturate (clamp and report) | stop (clamp, report, controlled stop);
                             #   default saturate; velocity_reaction / torque_reaction override it

pose_input:
  source: file              # bus (interpolator frames, config/pose_frames.dbc) | file
                             #   (trajectory CSV sampled at the period) | test_trajectory
                             #   (the report's (50)-(52)); default test_trajectory
  base_id: 0x1F0             # bus: identifier of POSE_X (the set uses base..base+5); default 0x1F0
  fd: false                  # bus: one 64-byte CAN FD frame instead of 4-5 classic; default false
  file: TRAJECTORY  # file: the trajectory (t, x, y, z, phi [, derivatives])
  t0: 0.0                    # test_trajectory: start time in the trajectory [s]; default 0
  duration: 10.0             # test_trajectory: length [s] > 0; default 10

logging:
  level: info                # trace | debug | info | warn | error | critical; default info

telemetry:
  path: ""                   # per-cycle CSV (desired/actual q, p, torques); "" = off; default "";
                             #   deltactd --telemetry overrides
  decimation: 1              # record every n-th cycle, >= 1; default 1
  capacity: 8192             # records buffered for the writer thread, >= 16; default 8192

status:
  socket: ""                 # unix socket for deltactl, e.g. /run/delta-ct/ROBOT/status.sock;
                             #   "" = none; default ""

rt:
  priority: 0                # SCHED_FIFO priority of the control thread, 1..99; 0 = SCHED_OTHER; default 80
  require_fifo: false        # true: refuse to run without SCHED_FIFO; default false (warn)
  # cpus: "1"                # CPU list of the control thread ("1", "0,2", "0-1"); absent = any
  lock_memory: false         # mlockall(MCL_CURRENT | MCL_FUTURE); default true
  require_lock: false        # true: refuse to run if mlockall fails; default false (warn)
  stack_prefault_kib: 256    # [KiB] stack touched on the control thread; default 256
  heap_prefault_kib: 4096    # [KiB] heap touched and kept at start; default 4096
