# Fault injection: the bridge's fault schedule natively (tools/faults is configured after
# tests/, so the test compiles the schedule itself); the faults on a kernel CAN bus
# (cmake/DeltaVcan.cmake), each scenario a run of scenario.sh checked from its captures.
delta_add_test(test_fault_line SOURCES test_fault_line.cpp ${PROJECT_SOURCE_DIR}/tools/faults/fault_line.cpp
               LIBS delta_canopen)
target_include_directories(test_fault_line PRIVATE ${PROJECT_SOURCE_DIR}/tools/faults)
if(TARGET delta_replay_stream)
  delta_add_test(test_hostile_stream SOURCES test_hostile_stream.cpp LIBS delta_replay_stream)
endif()
