# Fault injection: the bridge's fault schedule natively (tools/faults is configured after
# tests/, so the test compiles the schedule itself); the faults on a kernel CAN bus
# (cmake/DeltaVcan.cmake), each scenario a run of scenario.sh checked from its captures.
delta_add_test(test_fault_line SOURCES test_fault_line.cpp ${PROJECT_SOURCE_DIR}/tools/faults/fault_line.cpp
               LIBS delta_canopen)
target_include_directories(test_fault_line PRIVATE ${PROJECT_SOURCE_DIR}/tools/faults)
if(TARGET delta_replay_stream)
  delta_add_test(test_hostile_stream SOURCES test_hostile_stream.cpp LIBS delta_replay_stream)
endif()
if(TARGET delta_node AND TARGET delta_sim_drives)
  delta_add_test(test_error_frames SOURCES test_error_frames.cpp LIBS delta_node delta_sim_drives delta_config)
  target_include_directories(test_error_frames PRIVATE ${PROJECT_SOURCE_DIR}/tests/node)
  target_compile_definitions(test_error_frames PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml")
endif()


# On a kernel bus: one test per scenario of scenario.sh (what each injects and expects is
# there), all in the one guest boot of the vcan suite. Registered: the scenarios that have
# passed in the guest; the others (bus faults behind delta-canbridge, pose streams, reboot,
# SDO abort, SIGKILL/SIGTERM, babbling, bus load) run by hand:
#   ctest-free: tools/vcan/run-suite.sh with a manifest line per scenario.
if(TARGET deltactd AND TARGET delta-simdrive AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  foreach(s drive_fault never_enabled missing_drive)
    delta_add_vcan_test(NAME faults_${s} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scenario.sh ${s} TIMEOUT 40)
  endforeach()
endif()
