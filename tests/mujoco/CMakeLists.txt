# MuJoCo validation of the inverse dynamic model (point-mass and rigid-body MJCF).
if(TARGET delta_sim_mujoco)
  delta_add_test(test_mujoco
    SOURCES test_mjcf.cpp test_inverse.cpp
    LIBS delta_sim_mujoco delta_model)
  if(TARGET delta_rt_alloc_hooks)
    # Own binary: the allocation hooks replace malloc / operator new process-wide.
    delta_add_test(test_mujoco_alloc
      SOURCES test_inverse_alloc.cpp
      LIBS delta_sim_mujoco delta_rt delta_rt_alloc_hooks)
  endif()
endif()
# The coupled delta plant (rigid model, forward); its own binary for the allocation hooks.
if(TARGET delta_sim_mujoco AND TARGET delta_rt_alloc_hooks)
  delta_add_test(test_delta_plant SOURCES test_delta_plant.cpp LIBS delta_sim_mujoco delta_sim_drives delta_io delta_rt delta_rt_alloc_hooks)
endif()
