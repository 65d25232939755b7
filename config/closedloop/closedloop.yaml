# The closed-loop bench: the controller node against four simulated CiA 402 drives that
# move the rigid-body MuJoCo delta robot (true payload 0.5 kg), on the report's test
# trajectory (50)-(52) entered with a ramp from rest (tools/closedloop/README.md).
#
# One file for every run. tools/closedloop/make-config.sh RUN writes the file of one run
# by replacing exactly three lines, each marked "# per run":
#   model.reduction, control.mode, control.payload (the controller's payload BELIEF).
# Everything else, the drive gains in particular (delta-simdrive's defaults), is the same
# in every run. Keys and units are those of config/delta.yaml.

robot:
  geometry:
    r_a: 0.200               # [m]
    r_b: 0.045               # [m]
    l_a: 0.350               # [m]
    l_b: 0.8899              # [m]
    theta_deg: [0, 120, 240] # [deg]
    l_TP: 0.030              # [m]
    l_TO: 0.0                # [m]
  inertia:
    m_P: 0.13107             # [kg] without payload
    payload: 0.0             # [kg] the controller's belief is control.payload below
    m_BC: 0.071477           # [kg]
    Theta_BC: 0.0065928      # [kg m^2]
    m_T: 0.42140             # [kg]
    Theta_T: 0.020445        # [kg m^2]
    Theta_Tphi: 0.0007144    # [kg m^2]
    m_AB: 0.9109892          # [kg]
    l_AB: 0.1069968          # [m]
    Theta_motor: 0.0         # [kg m^2]
  gravity: 9.81              # [m/s^2]

model:
  reduction: 0               # per run: 0 full, 1 no shaft, 2 no rod mass m_BC1, 3 both

bus:
  interface: vcan0           # deltactd --iface overrides
  fd: false
  bitrate: 1000000
  sync: consumer             # the lock-step SYNC clock (delta-sync) starts every cycle;
                             #   the in-process bench (delta-closedloop sim) makes the node the producer
  period_us: 4000            # 250 Hz: four CSP drives with offsets fit a classic 1 Mbit/s bus
  heartbeat_ms: 100
  boot_timeout_ms: 30000     # generous: a TCG guest is 10-50x slower than the host (more when loaded)
  sdo_timeout_ms: 1000
  enable_timeout_ms: 30000

# rated_torque 6000 mN m x gear 10 = 60 N m at 1000 per mille at the crank (delta-simdrive
# --node-config gives the simulated drives the same); the drives'
# 0x6072 default (3500 per mille) then allows 210 N m, above the 108 N m peak of the
# trajectory with 0.5 kg; torque resolution 0.06 N m. heartbeat time-outs are long for
# the same reason as the boot time-out. interpolation: cubic: the drives interpolate a
# Hermite cubic between the knots (0x60C0 = -1, the velocity offsets as slopes; linear,
# 0x60C0 = 0, in csp_none, which sends no offsets), one period late: targets and offsets
# are computed for the knot's instant (delta-closedloop sim --interpolation overrides it).
drives:
  - {name: crank1, node_id: 1, gear_ratio: 10.0, counts_per_rev: 131072, rated_torque: 6000, torque_limit: 200.0,
     heartbeat_ms: 100, consumer_heartbeat_ms: 30000, heartbeat_timeout_ms: 30000,
     interpolation: cubic}
  - {name: crank2, node_id: 2, gear_ratio: 10.0, counts_per_rev: 131072, rated_torque: 6000, torque_limit: 200.0,
     heartbeat_ms: 100, consumer_heartbeat_ms: 30000, heartbeat_timeout_ms: 30000,
     interpolation: cubic}
  - {name: crank3, node_id: 3, gear_ratio: 10.0, counts_per_rev: 131072, rated_torque: 6000, torque_limit: 200.0,
     heartbeat_ms: 100, consumer_heartbeat_ms: 30000, heartbeat_timeout_ms: 30000,
     interpolation: cubic}
  - {name: phi, node_id: 4, gear_ratio: 10.0, counts_per_rev: 131072, rated_torque: 6000, torque_limit: 5.0,
     heartbeat_ms: 100, consumer_heartbeat_ms: 30000, heartbeat_timeout_ms: 30000,
     interpolation: cubic}

control:
  mode: csp_torque           # per run: csp_none | csp_velocity | csp_torque | cst_computed_torque
  payload: 0.5               # per run: [kg] the model's payload belief (true payload 0.5 kg)
  # computed_torque gains: the loop-delay rule (omega_n = 1 / (6 tau_d), zeta = 1; with the
  #   delay compensation tau_d = T / 2 = 2 ms: Kp = 6944 1/s^2, Kd = 167 1/s). The explicit
  #   (1000, 63) set here before was chosen for the uncompensated 2-period delay and left the
  #   CST loop three times softer than the rule.
  start:
    position_tolerance: 0.002  # [m] the trajectory starts at rest where the robot is
    speed_max: 0.1             # [m/s]
  monitor:
    late_us: 100000          # [us] lock-step: arrival times carry no meaning
  feedback_timeout_cycles: 3

limits:
  velocity: [40.0, 40.0, 40.0, 60.0]      # [rad/s]
  torque: [200.0, 200.0, 200.0, 5.0]      # [N m]
  reaction: saturate

pose_input:
  source: file               # the ramped-in test trajectory (delta-closedloop trajectory)
  file: closedloop-trajectory.csv  # relative to the working directory; make-config.sh sets it

logging:
  level: info

telemetry:
  path: ""                   # deltactd --telemetry sets it per run
  decimation: 1
  capacity: 16384

rt:
  priority: 0                # the bench runs unprivileged in the guest; timing is not measured here
  lock_memory: false
  stack_prefault_kib: 64
  heap_prefault_kib: 0
