# Simulated CiA 402 servo drives, the per-axis plant and the drive set (tools and tests only).
add_library(delta_sim_drives STATIC
  plant.cpp
  sim_drive.cpp
  drive_set.cpp
  enable_options.cpp)
target_include_directories(delta_sim_drives PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_sim_drives PUBLIC delta_canopen Threads::Threads PRIVATE delta_warnings)
if(TARGET delta_io)
  target_link_libraries(delta_sim_drives PUBLIC delta_io)
endif()
