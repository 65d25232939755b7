# The Debian packages (CPack DEB), from a build tree configured with
# -DCMAKE_INSTALL_PREFIX=/usr (the unit names /usr/bin/deltactd and /etc/delta-ct):
#   cpack --config BUILD/CPackConfig.cmake -B BUILD/package
# makes two packages:
#   delta-ct      the controller (deltactd, deltactl), its tools (delta-busload, delta-eds,
#                 delta-ident, delta-model, delta-replay, delta-rtbench, delta-sync,
#                 delta-capture), the template unit deltactd@.service, the system user
#                 (sysusers.d) and its folders (tmpfiles.d), the configuration of the
#                 instance deltactd@robot (/etc/delta-ct/robot.yaml, a conffile) and the
#                 simulated drive's EDS (/etc/delta-ct/eds/);
#   delta-ct-sim  what needs MuJoCo: the simulated drives (delta-simdrive), the validation
#                 against the multibody model (delta-validate), the closed-loop bench.
# Dependencies from the programs' shared libraries (dpkg-shlibdeps) and systemd (the
# maintainer scripts use systemd-sysusers and systemd-tmpfiles). The maintainer scripts
# are in systemd/debian/. tests/vcan_systemd/package_install.sh installs both packages in
# the vcan guest and runs deltactd@robot from them against the simulated drives.
include_guard(GLOBAL)

set(DELTA_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/delta-ct)
# The instance's configuration: config/delta.yaml, its status socket in the instance's
# RuntimeDirectory= (deltactl --socket /run/delta-ct/robot/status.sock).
file(READ ${PROJECT_SOURCE_DIR}/config/delta.yaml _yaml)
string(REPLACE "\n  socket: \"\"                 #" "\n  socket: /run/delta-ct/robot/status.sock  #" _robot "${_yaml}")
if(_robot STREQUAL _yaml)
  message(FATAL_ERROR "DeltaPackage: config/delta.yaml has no 'socket: \"\"' line to set for robot.yaml")
endif()
string(PREPEND _robot "# /etc/delta-ct/robot.yaml: the configuration of deltactd@robot.service, made from\n"
                      "# config/delta.yaml (every key documented there) with the status socket in the\n"
                      "# instance's runtime folder. Another robot: copy it to /etc/delta-ct/ROBOT.yaml.\n")
file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/package/robot.yaml CONTENT "${_robot}")
unset(_yaml)
unset(_robot)
install(FILES ${CMAKE_BINARY_DIR}/package/robot.yaml DESTINATION ${DELTA_CONFDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/eds DESTINATION ${DELTA_CONFDIR} FILES_MATCHING PATTERN "*.eds")
install(FILES ${PROJECT_SOURCE_DIR}/config/pose_frames.dbc DESTINATION ${CMAKE_INSTALL_DATADIR}/delta-ct)
install(FILES ${PROJECT_SOURCE_DIR}/config/closedloop/closedloop.yaml DESTINATION ${CMAKE_INSTALL_DATADIR}/delta-ct
        COMPONENT sim)

# dpkg's conffiles: everything installed under /etc/delta-ct.
file(GLOB _eds RELATIVE ${PROJECT_SOURCE_DIR}/config ${PROJECT_SOURCE_DIR}/config/eds/*.eds)
set(_conffiles "${DELTA_CONFDIR}/robot.yaml\n")
foreach(f IN LISTS _eds)
  string(APPEND _conffiles "${DELTA_CONFDIR}/${f}\n")
endforeach()
file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/package/control/conffiles CONTENT "${_conffiles}")
unset(_eds)
unset(_conffiles)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME delta-ct)
set(CPACK_PACKAGE_VENDOR delta-ct)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(DELTA_PACKAGE_CONTACT "delta-ct maintainers <root@localhost>" CACHE STRING
    "The Debian packages' Maintainer field")
set(CPACK_PACKAGE_CONTACT ${DELTA_PACKAGE_CONTACT})
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL Unspecified sim)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_COMPRESSION_TYPE xz)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_UNSPECIFIED_PACKAGE_NAME delta-ct)
string(CONCAT CPACK_DEBIAN_UNSPECIFIED_DESCRIPTION
       "real-time computed-torque controller for delta robots over CANopen\n"
       "deltactd reads Cartesian poses, computes the joints' positions, velocities and\n"
       "accelerations and a computed-torque feedforward from the robot's inverse dynamic\n"
       "model, and commands four CiA 402 servo drives over SocketCAN. One systemd instance\n"
       "per robot: deltactd@ROBOT reads /etc/delta-ct/ROBOT.yaml.")
set(CPACK_DEBIAN_UNSPECIFIED_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_UNSPECIFIED_PACKAGE_RECOMMENDS "can-utils")
set(CPACK_DEBIAN_UNSPECIFIED_PACKAGE_CONTROL_EXTRA
    "${CMAKE_BINARY_DIR}/package/control/conffiles;${PROJECT_SOURCE_DIR}/systemd/debian/postinst;${PROJECT_SOURCE_DIR}/systemd/debian/prerm;${PROJECT_SOURCE_DIR}/systemd/debian/postrm")

set(CPACK_DEBIAN_SIM_PACKAGE_NAME delta-ct-sim)
string(CONCAT CPACK_DEBIAN_SIM_DESCRIPTION
       "delta-ct's simulated drives and MuJoCo closed-loop bench\n"
       "delta-simdrive (simulated CiA 402 drives on a SocketCAN bus, with the delta robot as\n"
       "their load), delta-validate (the model against MuJoCo) and delta-closedloop.")
set(CPACK_DEBIAN_SIM_PACKAGE_DEPENDS "delta-ct (= ${PROJECT_VERSION})")

include(CPack)
