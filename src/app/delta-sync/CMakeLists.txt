# delta-sync: lock-step SYNC clock for closed-loop runs on vcan (tools/closedloop).
if(TARGET delta_io)
  find_package(CLI11 REQUIRED)
  add_executable(delta-sync main.cpp)
  target_link_libraries(delta-sync PRIVATE delta_io delta_canopen delta_rt CLI11::CLI11 delta_warnings)
  install(TARGETS delta-sync RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
