# delta-busload: the CAN bus-load budget table, computed by the master's own budget code.
find_package(CLI11 REQUIRED)
add_executable(delta-busload main.cpp)
target_link_libraries(delta-busload PRIVATE delta_canopen delta_node CLI11::CLI11 delta_warnings)
install(TARGETS delta-busload RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
