# delta-closedloop: the closed-loop bench (trajectory, in-process run, analysis of a vcan
# run, the table, the bus-less real-time run). Needs the node, the simulated drives and
# the MuJoCo plant.
if(TARGET delta_node AND TARGET delta_sim_drives AND TARGET delta_sim_mujoco)
  find_package(CLI11 REQUIRED)
  add_library(delta_closedloop STATIC closedloop.cpp)
  target_include_directories(delta_closedloop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(delta_closedloop PUBLIC delta_model delta_config PRIVATE delta_control delta_warnings)
  # The rig (bench drives, braked plant), shared with delta-soak.
  add_library(delta_closedloop_rig STATIC rig.cpp)
  target_include_directories(delta_closedloop_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(delta_closedloop_rig PUBLIC delta_node delta_sim_drives delta_sim_mujoco PRIVATE delta_warnings)
  add_executable(delta-closedloop main.cpp)
  target_link_libraries(delta-closedloop PRIVATE delta_closedloop delta_closedloop_rig delta_node delta_sim_drives delta_sim_mujoco
                        delta_rt delta_rt_alloc_hooks CLI11::CLI11 delta_warnings)
  install(TARGETS delta-closedloop RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT sim)
endif()
