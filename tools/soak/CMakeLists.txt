# delta-soak: the long run of one controller node in one process (tools/soak/soak.sh runs
# it, plots it and RELIABILITY.md reports it). Needs the node, the simulated drives and
# the MuJoCo plant.
if(TARGET delta_node AND TARGET delta_sim_drives AND TARGET delta_sim_mujoco)
  find_package(CLI11 REQUIRED)
  add_executable(delta-soak soak.cpp)
  target_link_libraries(delta-soak PRIVATE delta_closedloop_rig delta_node delta_sim_drives delta_sim_mujoco
                        CLI11::CLI11 delta_warnings)
  target_compile_definitions(delta-soak PRIVATE DELTA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(DELTA_BUILD_TESTS AND NOT DELTA_SANITIZE)
    # The half-minute soak (label native): the same checks as the 30-minute run (about
    # ten repetitions).
    add_test(NAME soak.short
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/soak.sh 0.5 --exe $<TARGET_FILE:delta-soak>
                     --out ${CMAKE_CURRENT_BINARY_DIR}/short --sample 3 --no-plot 1)
    set_tests_properties(soak.short PROPERTIES LABELS native TIMEOUT 300)
  endif()
endif()
