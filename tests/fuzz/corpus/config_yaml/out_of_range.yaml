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
  reduction: 7               # inverse dynamic model level; default 0:
                             #   0 full, 1 without telescopic shaft, 2 without rod mass m_BC1,
                             #   3 both (1 and 2). delta-model --reduction overrides it.
