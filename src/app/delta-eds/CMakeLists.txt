# delta-eds: an EDS (CiA 306) read and checked against a configuration, offline.
find_package(CLI11 REQUIRED)
add_executable(delta-eds main.cpp)
target_link_libraries(delta-eds PRIVATE delta_canopen delta_node CLI11::CLI11 delta_warnings)
install(TARGETS delta-eds RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
