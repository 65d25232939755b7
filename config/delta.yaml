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
  # friction:                # joint friction at the joint side, per joint (cranks 1..3, fourth
  #                          #   axis): tau_f = viscous qd + coulomb tanh(qd / smoothing); in the
  #                          #   feedforward, in delta-model's tau and in the simulated robot.
  #                          #   Optional section; absent = no friction. delta-ident fit writes it
  #   viscous: [0.3, 0.3, 0.3, 0.002]  # [N m s/rad] 4 values >= 0; default 0
  #   coulomb: [1.0, 1.0, 1.0, 0.02]   # [N m] 4 values >= 0; default 0
  #   smoothing: 0.05                  # [rad/s] width of the smoothed sign, > 0; default 0.05
  gravity: 9.81              # [m/s^2] acting along -z; default 9.81, >= 0

model:
  reduction: 0               # inverse dynamic model level; default 0:
                             #   0 full, 1 without telescopic shaft, 2 without rod mass m_BC1,
                             #   3 both (1 and 2). delta-model --reduction overrides it.
  shaft: equivalent          # the telescopic shaft in the model; default equivalent:
                             #   equivalent  the report's point masses m_T1, m_T2 = 2 Theta_T / L^2
                             #               (eqs. 29-30, m_T2 held constant in the derivatives)
                             #   rigid       a rigid rod of mass m_T, inertia Theta_T about its
                             #               midpoint (the simulated robot's shaft), exact

# ---- the controller node (deltactd) -------------------------------------------------
# Times in ms or us as the key says; torques at the joint (after the gear) in N m unless
# the key says mN m (motor side, as CiA 402 0x6076). Every key is optional unless marked.

bus:
  interface: can0            # SocketCAN interface; default can0; deltactd --iface overrides
  fd: false                  # false classic CAN, true CAN FD (interface MTU 72); default false
  bitrate: 1000000           # [bit/s] nominal (arbitration) rate, for the bus-load budget; default 1000000
  data_bitrate: 0            # [bit/s] CAN FD data-phase rate; 0 = the nominal rate; default 0
  sync: producer             # producer: the node sends SYNC every period; consumer: an
                             #   external SYNC (e.g. delta-replay) starts each cycle; default producer
  period_us: 4000            # [us] SYNC and control period, 100..100000; default 4000. With the
                             #   default PDOs four CSP drives need 1.9 ms of a classic 1 Mbit/s
                             #   bus per cycle (delta-busload): 250 Hz fits, 500 Hz needs CAN FD
  master_node_id: 127        # the node's own CANopen id (its heartbeat), 1..127; default 127
  heartbeat_ms: 100          # [ms] the node's heartbeat period; 0 = off; default 100
  boot_timeout_ms: 3000      # [ms] per drive: boot-up and operational wait; default 3000
  sdo_timeout_ms: 100        # [ms] per SDO transfer; default 100
  enable_timeout_ms: 1000    # [ms] to reach operation enabled; default 1000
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
    consumer_heartbeat_ms: 300  # [ms] drive's watch of the node's heartbeat (0x1016:1); 0 = off; default 300
    heartbeat_timeout_ms: 0  # [ms] node's time-out on the drive's heartbeat, counted from its reception (the kernel's receive stamp on SocketCAN); 0 = 2 x heartbeat_ms; default 0
    reset_communication: true  # NMT reset communication at boot; default true
    vendor_id: 0             # expected 0x1018:1 (decimal or "0x..."); 0 = accept any; default 0
    product_code: 0          # expected 0x1018:2; 0 = accept any; default 0
    pdo: csp_offsets         # the PDO layout, a preset (include/delta/canopen/pdo.hpp):
                             #   csp_offsets  RPDO1 controlword + target position, RPDO2 velocity
                             #                offset + torque offset, TPDO1 statusword + position
                             #                actual, TPDO2 velocity actual + torque actual (6 bytes
                             #                each, synchronous); the default for csp_* modes
                             #   cst          RPDO1 controlword + target torque, TPDO1 + TPDO2 as
                             #                csp_offsets; the default for cst_* modes
                             #   csp_torque8  one 8-byte RPDO (target position, torque offset,
                             #                controlword) and one 8-byte TPDO (statusword, position
                             #                actual, torque actual), both synchronous
                             #   csp_velocity8  RPDO1 target position + velocity offset (synchronous),
                             #                RPDO2 the controlword, event-driven (255: sent when it
                             #                changes, at most every two cycles), TPDO1 as csp_torque8
                             # or explicit lists instead of pdo (both rpdo and tpdo, PDO numbers 1..4,
                             # the others disabled; entries "0xINDEX:SUB/BITS", packed in order):
                             # rpdo:
                             #   - {number: 1, transmission: 1, map: ["0x607A:0/32", "0x60B2:0/16", "0x6040:0/16"]}
                             #   - {number: 2, transmission: 255, map: ["0x6040:0/16"]}
                             # tpdo:
                             #   - {number: 1, transmission: 1, map: ["0x6041:0/16", "0x6064:0/32", "0x6077:0/16"]}
                             #   transmission  0..240 synchronous (a TPDO every n-th SYNC), 254 / 255
                             #                event-driven; default 1
                             #   inhibit_us   [us] event-driven only: the least spacing of two frames
                             #                (RPDO: kept by the node, in whole cycles; TPDO: written
                             #                to the drive's 0x18xx:3; required for an event-driven
                             #                TPDO); default 0
                             #   event_ms     [ms] event-driven only: sent again after this long without
                             #                a change (TPDO: 0x18xx:5); default 0 = off
                             # The node uses what is mapped: without 0x60B1 no velocity offset is
                             # sent, without 0x606C the speed is estimated from the positions
                             # (canopen/master.hpp, JointFeedback), without 0x6077 there is no torque
                             # feedback (NaN in telemetry). A control mode that needs an object the
                             # layout lacks is refused: 0x6040 in an RPDO, 0x6041 and 0x6064 in a
                             # TPDO always; csp_* 0x607A, csp_velocity 0x60B1, csp_torque 0x60B2,
                             # cst_* 0x6071. The bus load is computed from the layout, event-driven
                             # PDOs at their highest rate (delta-busload --config FILE shows it).
    interpolation: linear    # CSP: what the drive does between SYNCs, which decides the instants the
                             #   node computes target and offsets for (include/delta/control/controller.hpp,
                             #   "CSP timing"): linear (0x60C0 = 0, the standard's: a line to the latched
                             #   target over the next period) | cubic (a Hermite cubic between (target,
                             #   velocity offset) knots, the torque offset ramped; linear in csp_none;
                             #   without 0x60B1 mapped, csp_torque8, the slopes from the targets, a
                             #   period later, in csp_none too; the node times it so)
                             #   | hold (no interpolation: the target held over the period); default linear.
                             #   0x60C0 and 0x60C2 (interpolation time period = bus.period_us, which must
                             #   be 1..255 times a power of ten seconds) are written at boot
    # interpolation_submode: -1  # the vendor's 0x60C0 value of cubic (default -1, the simulated drives')
                             #   or of hold (default: 0x60C0 not written); not with linear
    abort_connection_option: 3  # 0x6007 written at boot: what the drive does when it loses the
                             #   node (its heartbeat consumer, consumer_heartbeat_ms): 0 nothing,
                             #   1 fault, 2 disable voltage, 3 quick stop; negative: vendor-specific;
                             #   keep = not written (the drive's own); default 3
    quick_stop_option: 2     # 0x605A written at boot: 2 ramp down on the quick stop deceleration,
                             #   then switch on disabled; 6 the same, then hold in quick stop active;
                             #   0 disable at once; ... (CiA 402, -32768..8); keep = not written; default 2
    max_torque: 150.0        # [N m] at the crank, 0x6072 written at boot as per mille of the rated
                             #   motor torque through the gear (after reading 0x6076 when rated_torque
                             #   is not given); 0 = not written; default: limits.torque of this joint
                             # 0x1006 communication cycle period is written with bus.period_us [us], in
                             #   SYNC producer and consumer mode alike
    # sdo:                   # further SDO writes at boot, after 0x6060 and the above, before the PDOs:
    #   - {object: "0x6065:0/32", value: 100000}     # an integer of 8, 16 or 32 bits (decimal or 0x)
    #   - {object: "0x2010:0", string: "crank one"}  # a string of 1 to 64 bytes (more than 4: segmented)
    # eds: eds/delta-sim-drive.eds  # the drive's EDS (CiA 306), relative to this file's folder:
                             #   at start every object the boot reads or writes and every PDO entry
                             #   is checked against it (exists, type and length, access, PDO mapping
                             #   allowed, LowLimit/HighLimit), and 0x1018 is expected to match its
                             #   [DeviceInfo] VendorNumber/ProductNumber (vendor_id / product_code,
                             #   when given, must match them); refused with the EDS line and reason.
                             #   delta-eds check FILE.eds --config THIS.yaml shows the check; default none
  - {name: crank2, node_id: 2, gear_ratio: 10.0, torque_limit: 60.0}
  - {name: crank3, node_id: 3, gear_ratio: 10.0, torque_limit: 60.0}
  - {name: phi, node_id: 4, gear_ratio: 10.0, torque_limit: 5.0}

control:
  mode: csp_torque           # csp_none (report Fig. 1: position only) | csp_velocity (Fig. 2:
                             #   + velocity offset) | csp_torque (Fig. 3: + computed-torque
                             #   feedforward as torque offset) | cst_pd (node closes the loop:
                             #   tau_ff + Kp e + Kd e') | cst_computed_torque (tau = M(q)(qdd_d +
                             #   Kd e' + Kp e) + h); default csp_torque. model.reduction applies.
  payload: 0.0               # [kg] the model's payload belief at start; default robot.inertia.payload;
                             #   deltactl payload KG changes it at run time
  max_payload: 20.0          # [kg] larger payload values are refused; default 20
  payload_rate: 20.0         # [kg/s] a payload change (deltactl payload) ramps the model's belief at
                             #   this rate instead of stepping the torque; >= 0, 0 = at once; default 20
  start_on_launch: after_clean_exit  # after_clean_exit: start the robot at launch unless the last run
                             #   did not end cleanly (crash, kill, exit status != 0: then wait for
                             #   deltactl start); always: at every launch; never: always wait;
                             #   default after_clean_exit (status.state_file tells the runs apart)
  payload_estimation: off    # the payload online, from the drives' measured torque (0x6077) against
                             #   the model, in the control cycle; default off:
                             #   off     no estimate
                             #   report  estimate (telemetry payload_est, deltactl status); the
                             #           belief stays
                             #   adapt   estimate, and the belief follows it at payload_rate (the
                             #           ramp of a deltactl payload change, which adapt starts from)
                             #   Needs the robot identified (delta-ident fit) and 0x6077 in the
                             #   feedback; the estimate is bounded to [0, max_payload]
  # payload_estimator:       # tuning of the estimate (optional)
  #   time_constant: 0.1     # [s] memory of the recursive least squares, > 0; default 0.1
  #   min_information: 1.0   # [(N m/kg)^2] a cycle counts only above this sum of squared
  #                          #   torques per kg over the cranks taken; >= 0; default 1
  #   min_speed: 0.15        # [rad/s] a crank with Coulomb friction counts only above this
  #                          #   speed (not at standstill); default 3 x robot.friction.smoothing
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
  pose_lookahead: true       # file and built-in sources: the poses of the instants the drives need
                             #   (drives[].interpolation) are read from the source instead of
                             #   extrapolated from the current one; default true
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
  source: test_trajectory    # bus (interpolator frames, config/pose_frames.dbc) | file
                             #   (trajectory CSV sampled at the period) | test_trajectory
                             #   (the report's (50)-(52)) | pick_place (the standard cycle
                             #   below, from rest at its pick point); default test_trajectory
  base_id: 0x1F0             # bus: identifier of POSE_X (the set uses base..base+5); default 0x1F0
  fd: false                  # bus: one 64-byte CAN FD frame instead of 4-5 classic; default false
  # file: /etc/delta-ct/path.csv  # file: the trajectory (t, x, y, z, phi [, derivatives])
  t0: 0.0                    # test_trajectory, pick_place: start time in the trajectory [s]; default 0
  duration: 10.0             # test_trajectory, pick_place: length [s] > 0; default 10
  pick_place:                # pick_place: 25 mm up, 305 mm across, 25 mm down, dwell, and back, each
                             #   motion a 7th-order rest-to-rest polynomial, the across move starting
                             #   half a lift in and the lowering half a lift before it ends
                             #   (include/delta/model/pick_place.hpp); defaults: 6.67 m/s, 229 m/s^2
    center: [0.0, 0.0, -0.78]  # [m] midway between pick and place, at their height; default as shown
    direction_deg: 0.0       # [deg] of the across move in the base plane; default 0
    width: 0.305             # [m] pick to place, >= 0; default 0.305
    height: 0.025            # [m] the lift, >= 0; default 0.025
    lift_time: 0.05          # [s] each vertical motion, > 0; default 0.05
    across_time: 0.1         # [s] the across motion, >= lift_time; default 0.1
    dwell: 0.05              # [s] at the pick and at the place point, >= 0; default 0.05

logging:
  level: info                # trace | debug | info | warn | error | critical; default info

telemetry:
  path: ""                   # per-cycle CSV (desired/actual q, p, torques); "" = off; default "";
                             #   deltactd --telemetry overrides. Columns: include/delta/node/telemetry.hpp;
                             #   t_s is the node's (wall) clock, trajectory time is cycle x period
  decimation: 1              # record every n-th cycle, >= 1; default 1
  capacity: 8192             # records buffered for the writer thread, >= 16; default 8192

status:
  socket: ""                 # unix socket for deltactl, e.g. /run/delta-ct/ROBOT/status.sock;
                             #   "" = none; default "". An existing path is taken over only if it
                             #   is a stale socket; anything else there is refused at start
  state_file: ""             # how the last run ended (control.start_on_launch); "" = the default,
                             #   $STATE_DIRECTORY/deltactd.state under systemd, none by hand

rt:
  priority: 80               # SCHED_FIFO priority of the control thread, 1..99; 0 = SCHED_OTHER; default 80
  require_fifo: false        # true: refuse to run without SCHED_FIFO; default false (warn)
  # cpus: "1"                # CPU list of the control thread ("1", "0,2", "0-1"); absent = any
  lock_memory: true          # mlockall(MCL_CURRENT | MCL_FUTURE); default true
  require_lock: false        # true: refuse to run if mlockall fails; default false (warn)
  stack_prefault_kib: 256    # [KiB] stack touched on the control thread; default 256
  heap_prefault_kib: 4096    # [KiB] heap touched and kept at start; default 4096
