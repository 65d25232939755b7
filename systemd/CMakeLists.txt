# Installs the service template, the system user and the folders it lives in. The unit
# names /usr/bin/deltactd and /etc/delta-ct: install with -DCMAKE_INSTALL_PREFIX=/usr (as the
# Debian package does, cmake/DeltaPackage.cmake).
include(GNUInstallDirs)
set(DELTA_SYSTEMD_UNITDIR "lib/systemd/system" CACHE STRING "Where systemd unit files are installed")
set(DELTA_SYSUSERSDIR "lib/sysusers.d" CACHE STRING "Where sysusers.d files are installed")
set(DELTA_TMPFILESDIR "lib/tmpfiles.d" CACHE STRING "Where tmpfiles.d files are installed")
install(FILES ${CMAKE_CURRENT_LIST_DIR}/deltactd@.service DESTINATION ${DELTA_SYSTEMD_UNITDIR})
install(FILES ${CMAKE_CURRENT_LIST_DIR}/deltact.sysusers DESTINATION ${DELTA_SYSUSERSDIR} RENAME deltact.conf)
install(FILES ${CMAKE_CURRENT_LIST_DIR}/deltact.tmpfiles DESTINATION ${DELTA_TMPFILESDIR} RENAME delta-ct.conf)
