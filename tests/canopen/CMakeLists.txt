# CANopen protocol: codecs, PDO, SDO client, CiA 402 driver, scaling, bus load, master.
delta_add_test(test_canopen
  SOURCES test_cia301.cpp test_pdo.cpp test_sdo_client.cpp test_cia402_driver.cpp
          test_scaling.cpp test_busload.cpp test_master.cpp test_pdo_plan.cpp test_sdo_segmented.cpp
          test_eds.cpp test_eds_check.cpp
  LIBS delta_canopen delta_io)
# The data sheets the EDS tests read: the simulated drive's (shipped) and the tests' own.
target_compile_definitions(test_canopen PRIVATE DELTA_SIM_EDS="${PROJECT_SOURCE_DIR}/config/eds/delta-sim-drive.eds"
                                                DELTA_TEST_EDS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/eds")

# The cyclic path under the allocation hooks (they replace operator new / malloc process-wide).
delta_add_test(test_canopen_noalloc
  SOURCES test_master_noalloc.cpp
  LIBS delta_canopen delta_rt delta_rt_alloc_hooks)

# The master against the sim layer's CiA 402 drives, when that layer is built.
if(TARGET delta_sim_drives)
  delta_add_test(test_canopen_simdrive
    SOURCES test_master_simdrive.cpp
    LIBS delta_canopen delta_io delta_sim_drives)
endif()

# delta-eds check as a user runs it (the tool's output, exit codes and messages).
if(TARGET delta-eds)
  add_test(NAME delta_eds.cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/delta_eds_cli.sh $<TARGET_FILE:delta-eds>
                                      ${PROJECT_SOURCE_DIR})
  set_tests_properties(delta_eds.cli PROPERTIES LABELS native TIMEOUT 60)
endif()
