# Fault injection: the bridge's fault schedule natively (tools/faults is configured after
# tests/, so the test compiles the schedule itself); the faults on a kernel CAN bus
# (cmake/DeltaVcan.cmake), each scenario a run of scenario.sh checked from its captures.
delta_add_test(test_fault_line SOURCES test_fault_line.cpp ${PROJECT_SOURCE_DIR}/tools/faults/fault_line.cpp
               LIBS delta_canopen)
target_include_directories(test_fault_line PRIVATE ${PROJECT_SOURCE_DIR}/tools/faults)
if(TARGET delta_sync_gate)
  delta_add_test(test_sync_gate SOURCES test_sync_gate.cpp LIBS delta_sync_gate)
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
# there), all in the one guest boot of the vcan suite, together under 150 s of guest time
# (a scenario takes 3-15 s in a TCG guest: boot of the drives, the run, the capture check).
# Registered: a drive that faults, reboots, loses its heartbeat, refuses an SDO, never
# enables or is missing; the node killed or stopped; a pose stream with a NaN or that
# stops; an infeasible bus load; the drives' feedback lost in bursts behind the bridge
# (measured: these 12 take 95-115 s in a TCG guest on a loaded host).
# Passed in the guest too, left out for the suite's time: following_error pose_inf
# pose_jump pose_backwards pose_skip pose_repeat unreachable singular babble delay
# duplicate reorder loss_10pct. loss_1pct keeps tracking but every lost frame stalls the
# lock-step SYNC clock (~25 s a run). Run any of them with tools/vcan/run-suite.sh and a
# manifest line each:
#   vcan_test 'babble' '40' '<source>/tests/vcan_faults/scenario.sh' 'babble'
if(TARGET deltactd AND TARGET delta-simdrive AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  # TIMEOUT is the guard that kills a hung scenario, not a bound of what it measures: a
  # scenario takes 5-25 s in the emulated guest on a loaded machine.
  foreach(s drive_fault never_enabled missing_drive drive_reboot heartbeat_stop sdo_abort sigkill sigterm
            pose_nan pose_stop pose_jump unreachable singular config_busload loss_burst)
    delta_add_vcan_test(NAME faults_${s} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scenario.sh ${s} TIMEOUT 60)
  endforeach()
endif()
