# The controller node: configuration, the closed loop against simulated drives, and the
# cycle under the allocation and system call guards.
delta_add_test(node_config SOURCES test_config.cpp test_config_pdo.cpp test_config_eds.cpp LIBS delta_node)
target_compile_definitions(node_config PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml"
                           DELTA_SIM_EDS="${PROJECT_SOURCE_DIR}/config/eds/delta-sim-drive.eds"
                           DELTA_TEST_EDS_DIR="${PROJECT_SOURCE_DIR}/tests/canopen/eds")

if(TARGET delta_sim_drives)
  delta_add_test(node_closed_loop SOURCES test_closed_loop.cpp LIBS delta_node delta_sim_drives)
  target_compile_definitions(node_closed_loop PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml")
endif()
if(TARGET delta_sim_drives)
  # drives enabling slowly and brakes releasing late: the enabled cranks hold (in process)
  delta_add_test(node_enable_hold SOURCES test_enable_hold.cpp LIBS delta_node delta_sim_drives)
  target_compile_definitions(node_enable_hold PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml")
endif()
if(TARGET delta_sim_drives)
  delta_add_test(node_cycle_guard SOURCES test_cycle_guard.cpp LIBS delta_node delta_sim_drives delta_rt_alloc_hooks)
  target_compile_definitions(node_cycle_guard PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml")
endif()
if(TARGET delta_sim_drives)
  delta_add_test(node_status SOURCES test_status.cpp LIBS delta_node delta_sim_drives)
  target_compile_definitions(node_status PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml")
endif()
