# Simulated CiA 402 drives on the loopback bus.
delta_add_test(test_sim_drives
  SOURCES test_sim_sdo_nmt.cpp test_sim_pdo.cpp test_sim_state.cpp test_sim_motion.cpp test_sim_scaling.cpp test_sim_master.cpp
          test_sim_eds.cpp
  LIBS delta_sim_drives delta_io delta_canopen)
target_compile_definitions(test_sim_drives PRIVATE DELTA_SIM_EDS="${PROJECT_SOURCE_DIR}/config/eds/delta-sim-drive.eds")

# delta-simdrive on a real kernel bus (vcan), checked with candump (see cmake/DeltaVcan.cmake).
if(TARGET delta-simdrive AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  delta_add_vcan_test(NAME sim_simdrive
                      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_simdrive.sh $<TARGET_FILE:delta-simdrive>
                      TIMEOUT 60)
endif()
