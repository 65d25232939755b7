# Installs the service template and the system user definition.
include(GNUInstallDirs)
set(DELTA_SYSTEMD_UNITDIR "lib/systemd/system" CACHE STRING "Where systemd unit files are installed")
set(DELTA_SYSUSERSDIR "lib/sysusers.d" CACHE STRING "Where sysusers.d files are installed")
install(FILES ${CMAKE_CURRENT_LIST_DIR}/deltactd@.service DESTINATION ${DELTA_SYSTEMD_UNITDIR})
install(FILES ${CMAKE_CURRENT_LIST_DIR}/deltact.sysusers DESTINATION ${DELTA_SYSUSERSDIR} RENAME deltact.conf)
