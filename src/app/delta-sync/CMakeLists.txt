# delta-sync: lock-step SYNC clock for closed-loop runs on vcan (tools/closedloop, the vcan
# suites). The per-cycle decision (cycle_gate.cpp) is a library of its own for its test
# (tests/vcan_faults/test_sync_gate.cpp).
if(TARGET delta_io)
  find_package(CLI11 REQUIRED)
  add_library(delta_sync_gate STATIC cycle_gate.cpp)
  target_include_directories(delta_sync_gate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(delta_sync_gate PUBLIC delta_canopen PRIVATE delta_warnings)
  add_executable(delta-sync main.cpp)
  target_link_libraries(delta-sync PRIVATE delta_sync_gate delta_io delta_canopen delta_rt CLI11::CLI11 delta_warnings)
  install(TARGETS delta-sync RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
