# CANopen scenarios on vcan as separate processes (deltactd, delta-simdrive, delta-sync,
# candump, cangen), each checked from its candump capture with delta-capture (tools/capture),
# and the bus load computed by the node against the capture (csp, cst, csp-fd500).
# Native: delta-capture's unit tests. csp runs before garbage (its clean setpoint stream).
if(TARGET delta_node AND EXISTS ${PROJECT_SOURCE_DIR}/tools/capture/capture.hpp)
  delta_add_test(test_capture SOURCES test_capture.cpp LIBS delta_capture)
  target_compile_definitions(test_capture PRIVATE DELTA_CAN_YAML="${CMAKE_CURRENT_SOURCE_DIR}/can.yaml")
endif()

if(TARGET deltactd AND TARGET delta-simdrive AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  foreach(s csp cst csp-fd500 csp-torque8 csp-velocity8 fd1000 garbage fault heartbeat kill reject-mode sdo-abort sdo-timeout)
    delta_add_vcan_test(NAME can_${s} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scenario.sh ${s} TIMEOUT 45)
  endforeach()
endif()
