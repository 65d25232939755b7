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

# The Debian packages (cmake/DeltaPackage.cmake): built and checked natively (package.deb:
# contents, conffiles, maintainer scripts, every needed library's package a dependency),
# then installed with dpkg in the vcan guest, deltactd@robot run from them against the
# simulated drives, removed and purged (package_install). Only for a build tree configured
# with -DCMAKE_INSTALL_PREFIX=/usr (tools/test.sh does), the prefix the unit names.
if(TARGET deltactd AND TARGET delta-simdrive AND CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  add_test(NAME package.deb COMMAND bash ${PROJECT_SOURCE_DIR}/tests/package/make_deb.sh ${CMAKE_BINARY_DIR}
                                    ${PROJECT_SOURCE_DIR})
  set_tests_properties(package.deb PROPERTIES LABELS native TIMEOUT 600)
  delta_add_vcan_test(NAME package_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_install.sh TIMEOUT 180)
  # the guest's initramfs is made from the build tree: the packages must be there first
  set_property(GLOBAL APPEND PROPERTY DELTA_VCAN_DEPENDS package.deb)
endif()
