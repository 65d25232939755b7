# Fault injection: the bridge's fault schedule natively (tools/faults is configured after
# tests/, so the test compiles the schedule itself); the faults on a kernel CAN bus
# (cmake/DeltaVcan.cmake), each scenario a run of scenario.sh checked from its captures.
delta_add_test(test_fault_line SOURCES test_fault_line.cpp ${PROJECT_SOURCE_DIR}/tools/faults/fault_line.cpp
               LIBS delta_canopen)
target_include_directories(test_fault_line PRIVATE ${PROJECT_SOURCE_DIR}/tools/faults)
if(TARGET delta_sync_gate)
  delta_add_test(test_sync_gate SOURCES test_sync_gate.cpp LIBS delta_sync_gate)
endif()
# delta-capture's checks for these scenarios (tools/capture is configured after tests/: the
# library is linked by name), on the layout of tests/vcan_can/can.yaml.
if(TARGET delta_node AND EXISTS ${PROJECT_SOURCE_DIR}/tools/capture/capture.hpp)
  delta_add_test(test_capture_faults SOURCES test_capture_faults.cpp LIBS delta_capture)
  target_compile_definitions(test_capture_faults PRIVATE DELTA_CAN_YAML="${PROJECT_SOURCE_DIR}/tests/vcan_can/can.yaml")
  target_include_directories(test_capture_faults PRIVATE ${PROJECT_SOURCE_DIR}/tests/vcan_can)
endif()
if(TARGET delta_replay_stream)
  delta_add_test(test_hostile_stream SOURCES test_hostile_stream.cpp LIBS delta_replay_stream)
endif()
if(TARGET delta_node AND TARGET delta_sim_drives)
  delta_add_test(test_error_frames SOURCES test_error_frames.cpp LIBS delta_node delta_sim_drives delta_config)
  target_include_directories(test_error_frames PRIVATE ${PROJECT_SOURCE_DIR}/tests/node)
  target_compile_definitions(test_error_frames PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml")
endif()


# On a kernel bus: one test per scenario of scenario.sh (what each injects and expects is
# there), all in the one guest boot of the vcan suite. Registered: a drive that faults,
# reboots, loses its heartbeat, refuses an SDO, never enables or is missing; the node
# killed or stopped; a pose stream with a NaN, infinities, a 1 m step, time running
# backwards, a skipped counter, or that stops; trajectories to an unreachable and a
# singular pose; an infeasible bus load; frames lost (1 %, 10 %, bursts), delayed,
# duplicated or reordered behind the bridge; a babbling sender.
# Measured in one guest boot on a loaded two-core host (load average 5-6): the first 15
# took 209 s together, the next nine (loss_1pct .. pose_skip, 19-25 s each, babble 15 s)
# 185 s. Passed in that boot too, left out to keep the added guest time near 3 minutes:
# pose_repeat (21 s; the counter fault that pose_skip covers) and following_error (11 s;
# the drive-fault path that drive_fault covers, another EMCY code). Run them by name with
# tools/vcan/run-suite.sh and a manifest line each:
#   vcan_test 'faults_following_error' '60' '<source>/tests/vcan_faults/scenario.sh' 'following_error'
if(TARGET deltactd AND TARGET delta-simdrive AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  # TIMEOUT is the guard that kills a hung scenario, not a bound of what it measures: a
  # scenario takes 5-30 s in the emulated guest on a loaded machine (each waits at most 30 s
  # for the node's end itself).
  foreach(s drive_fault never_enabled missing_drive drive_reboot heartbeat_stop sdo_abort sigkill sigterm
            pose_nan pose_stop pose_jump unreachable singular config_busload loss_burst
            loss_1pct loss_10pct delay duplicate reorder babble pose_inf pose_backwards pose_skip)
    delta_add_vcan_test(NAME faults_${s} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scenario.sh ${s} TIMEOUT 60)
  endforeach()
endif()
