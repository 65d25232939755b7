# deltactd: the controller node daemon. Its life (run_daemon) is a library of its own, so
# that the tests' harness (tests/daemon) runs the same daemon on an in-process bus.
find_package(CLI11 REQUIRED)
add_library(deltactd_daemon STATIC daemon.cpp lifecycle.cpp)
target_include_directories(deltactd_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(deltactd_daemon PUBLIC delta_node delta_io PRIVATE CLI11::CLI11 spdlog::spdlog delta_warnings)
add_executable(deltactd main.cpp)
target_link_libraries(deltactd PRIVATE deltactd_daemon delta_io delta_rt_alloc_hooks delta_warnings)
install(TARGETS deltactd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
