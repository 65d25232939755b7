# delta-replay: the interpolator's stand-in, pose frames of a trajectory on SYNC.
# The stream (timing, ramps, faults) is a library of its own for the native tests.
add_library(delta_replay_stream STATIC stream.cpp)
target_include_directories(delta_replay_stream PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(delta_replay_stream PUBLIC delta_control delta_model PRIVATE delta_warnings)
if(EXISTS ${DELTA_INCLUDE_DIR}/delta/io/socketcan.hpp AND TARGET delta_io)
  find_package(CLI11 REQUIRED)
  add_executable(delta-replay main.cpp)
  target_link_libraries(delta-replay PRIVATE delta_replay_stream delta_config delta_io CLI11::CLI11 spdlog::spdlog
                        delta_warnings)
  install(TARGETS delta-replay RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
