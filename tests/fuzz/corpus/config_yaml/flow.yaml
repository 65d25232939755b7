robot: {geometry: {r_a: 0.2, r_b: 0.045, l_a: 0.35, l_b: 0.8899, theta_deg: [0, 120, 240], l_TP: 0.03, l_TO: 0.0}, inertia: {m_P: 0.13107, m_BC: 0.071477, Theta_BC: 0.0065928, m_T: 0.4214, Theta_T: 0.020445, Theta_Tphi: 0.0007144, m_AB: 0.9109892, l_AB: 0.1069968}}
model: {reduction: 3}
