# delta-simdrive: simulated CiA 402 drives on a SocketCAN interface (vcan for tests).
# Built once the SocketCAN transport exists; the delta plant when MuJoCo is there, the
# daemon's drive configuration (--node-config) when the node layer is.
if(EXISTS ${DELTA_INCLUDE_DIR}/delta/io/socketcan.hpp AND TARGET delta_io)
  find_package(CLI11 REQUIRED)
  add_executable(delta-simdrive main.cpp)
  target_link_libraries(delta-simdrive PRIVATE delta_sim_drives delta_io delta_config delta_model CLI11::CLI11
                        spdlog::spdlog delta_warnings)
  if(TARGET delta_sim_mujoco)
    target_link_libraries(delta-simdrive PRIVATE delta_sim_mujoco)
    target_compile_definitions(delta-simdrive PRIVATE DELTA_SIMDRIVE_DELTA_PLANT)
  endif()
  if(TARGET delta_node)
    target_link_libraries(delta-simdrive PRIVATE delta_node)
    target_compile_definitions(delta-simdrive PRIVATE DELTA_SIMDRIVE_NODE_CONFIG)
  endif()
  install(TARGETS delta-simdrive RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT sim)
endif()
