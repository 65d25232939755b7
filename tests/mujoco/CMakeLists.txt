# MuJoCo validation of the inverse dynamic model (point-mass and rigid-body MJCF).
if(TARGET delta_sim_mujoco)
  delta_add_test(test_mujoco
    SOURCES test_mjcf.cpp test_inverse.cpp
    LIBS delta_sim_mujoco delta_model)
endif()
