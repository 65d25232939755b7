# delta-simdrive: simulated CiA 402 drives on a SocketCAN interface (vcan for tests).
# Built once the SocketCAN transport exists.
if(EXISTS ${DELTA_INCLUDE_DIR}/delta/io/socketcan.hpp AND TARGET delta_io)
  find_package(CLI11 REQUIRED)
  add_executable(delta-simdrive main.cpp)
  target_link_libraries(delta-simdrive PRIVATE delta_sim_drives delta_io CLI11::CLI11 spdlog::spdlog
                        delta_warnings)
  install(TARGETS delta-simdrive RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
