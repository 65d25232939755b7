# Simulated CiA 402 drives on the loopback bus.
delta_add_test(test_sim_drives
  SOURCES test_sim_sdo_nmt.cpp test_sim_pdo.cpp test_sim_state.cpp test_sim_motion.cpp
  LIBS delta_sim_drives delta_io)
