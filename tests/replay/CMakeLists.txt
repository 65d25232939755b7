# delta-replay: the stream natively; the program on a kernel bus against a candump capture.
if(TARGET delta_replay_stream)
  delta_add_test(test_replay_stream SOURCES test_replay_stream.cpp LIBS delta_replay_stream)
endif()

# On a kernel bus (cmake/DeltaVcan.cmake), checked from a candump capture with the DBC.
add_executable(replay_check_capture check_capture.cpp)
target_link_libraries(replay_check_capture PRIVATE delta_model delta_warnings)
if(TARGET delta-replay AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  delta_add_vcan_test(NAME replay_sync
                      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_replay.sh $<TARGET_FILE:delta-replay>
                              $<TARGET_FILE:replay_check_capture> ${PROJECT_SOURCE_DIR}/config/pose_frames.dbc
                      TIMEOUT 90)
endif()
if(TARGET delta-simdrive AND TARGET delta_sim_mujoco AND TARGET delta_node
   AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  delta_add_vcan_test(NAME simdrive_delta_lockstep
                      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_simdrive_delta.sh $<TARGET_FILE:delta-simdrive>
                              ${PROJECT_SOURCE_DIR}/config/delta.yaml
                      TIMEOUT 90)
endif()
