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

