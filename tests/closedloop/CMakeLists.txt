# The closed-loop proof: the node against simulated drives moving the MuJoCo robot.
#  - closedloop (native): in one process, lock-step on a simulated clock (delta-closedloop sim)
#  - closedloop_vcan (vcan): separate processes on a kernel CAN bus, lock-step (delta-sync)
if(TARGET delta_node AND TARGET delta_sim_drives AND TARGET delta_sim_mujoco)
  delta_add_test(closedloop_bench SOURCES test_closedloop.cpp ${PROJECT_SOURCE_DIR}/tools/closedloop/closedloop.cpp
                 LIBS delta_model delta_config)
  target_include_directories(closedloop_bench PRIVATE ${PROJECT_SOURCE_DIR}/tools/closedloop)
  target_compile_definitions(closedloop_bench PRIVATE DELTA_CLOSEDLOOP="$<TARGET_FILE:delta-closedloop>"
                             DELTA_CLOSEDLOOP_YAML="${PROJECT_SOURCE_DIR}/config/closedloop/closedloop.yaml")
  add_dependencies(closedloop_bench delta-closedloop)
  # The vcan set takes minutes in a TCG guest (about 7 for the eight runs on a loaded
  # machine, BENCHMARKS.md "Closed loop"), too long for the vcan suite of tools/test.sh:
  # tools/run.sh runs it with its own manifest; CTest only on request.
  # Drives that enable at their own pace (one in 200 ms, a brake releasing late): the robot
  # starts and runs, no crank drifts while the others enable (two short runs, in the suite).
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  delta_add_vcan_test(NAME closedloop_enable_hold TIMEOUT 400 COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/enable_hold_vcan.sh)
  option(DELTA_CLOSEDLOOP_VCAN_TEST "Register the closed-loop vcan runs with CTest" OFF)
  if(DELTA_CLOSEDLOOP_VCAN_TEST)
    include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
    delta_add_vcan_test(NAME closedloop_vcan TIMEOUT 1200 COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/closedloop_vcan.sh)
  endif()
endif()

# The drives' CSP interpolation (cubic with the velocity offsets, 0x60C0) and its selection
# in the node configuration.
if(TARGET delta_node AND TARGET delta_sim_drives)
  delta_add_test(csp_interpolation SOURCES test_csp_interpolation.cpp LIBS delta_sim_drives delta_node delta_config)
  target_compile_definitions(csp_interpolation PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/closedloop/closedloop.yaml")
endif()

# The node's CSP timing per drive interpolation, measured on the simulated drives' demand.
if(TARGET delta_sim_drives)
  delta_add_test(interpolation_timing SOURCES test_interpolation_timing.cpp LIBS delta_sim_drives delta_control)
  target_include_directories(interpolation_timing PRIVATE ${PROJECT_SOURCE_DIR}/tests/control)
endif()
