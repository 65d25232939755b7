# deltactd as a service of a real systemd manager (root's user instance in the vcan
# guest) from the shipped unit systemd/deltactd@.service: READY=1 after the drives are
# enabled, restart after SIGKILL and after a watchdog time-out, SIGTERM a clean stop that
# is not restarted; the capture checked per life of the node (systemd_restart.sh). One
# test in the vcan suite's guest boot; tools/vcan/run-suite.sh adds systemd to the guest
# only for tests of this directory. Measured guest time: see README "Tests on a CAN bus".
if(TARGET deltactd AND TARGET delta-simdrive AND TARGET delta-sync
   AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)
  delta_add_vcan_test(NAME faults_systemd_restart COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_restart.sh TIMEOUT 180)
endif()
