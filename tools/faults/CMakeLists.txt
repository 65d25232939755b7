# Fault injection on a kernel CAN bus: delta-canbridge (a gateway between two interfaces
# that loses, delays, duplicates and reorders frames, seeded) and its fault schedule, a
# library of its own for the native tests (tests/vcan_faults).
add_library(delta_fault_line STATIC fault_line.cpp)
target_include_directories(delta_fault_line PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(delta_fault_line PUBLIC delta_canopen PRIVATE delta_warnings)
if(TARGET delta_io)
  find_package(CLI11 REQUIRED)
  add_executable(delta-canbridge canbridge.cpp)
  target_link_libraries(delta-canbridge PRIVATE delta_fault_line delta_io CLI11::CLI11 delta_warnings)
endif()
