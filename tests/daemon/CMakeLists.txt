# The daemon as a program: deltactd-sim runs deltactd's code (run_daemon) on an
# in-process bus with simulated drives, and test_daemon drives it as a subprocess
# (signals, the status socket and deltactl, exit statuses, lock, start policy, telemetry,
# the drives left quiet), natively.
if(TARGET deltactd_daemon AND TARGET delta_sim_drives AND TARGET deltactl)
  add_executable(deltactd-sim deltactd_sim.cpp)
  target_link_libraries(deltactd-sim PRIVATE deltactd_daemon delta_sim_drives delta_config delta_rt_alloc_hooks delta_warnings)
  delta_add_test(test_daemon SOURCES test_daemon.cpp LIBS delta_node)
  add_dependencies(test_daemon deltactd-sim deltactl)
  target_compile_definitions(test_daemon PRIVATE
    DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml"
    DELTACTD_SIM="$<TARGET_FILE:deltactd-sim>"
    DELTACTL="$<TARGET_FILE:deltactl>")
endif()
