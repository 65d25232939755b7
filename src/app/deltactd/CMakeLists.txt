# deltactd: the controller node daemon.
find_package(CLI11 REQUIRED)
add_executable(deltactd main.cpp)
target_link_libraries(deltactd PRIVATE delta_node delta_io delta_rt_alloc_hooks CLI11::CLI11 spdlog::spdlog delta_warnings)
install(TARGETS deltactd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
