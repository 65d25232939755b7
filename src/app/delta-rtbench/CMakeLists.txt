# delta-rtbench: the periodic real-time loop at a given rate with a given workload,
# its latency / compute-time percentiles, and cyclictest in the same run for comparison.
find_package(CLI11 REQUIRED)
add_executable(delta-rtbench main.cpp)
target_link_libraries(delta-rtbench PRIVATE delta_rt delta_rt_alloc_hooks delta_model CLI11::CLI11 delta_warnings)
install(TARGETS delta-rtbench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
