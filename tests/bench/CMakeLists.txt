# delta_bench: one Google Benchmark binary from every tests/bench/*.cpp (not a CTest test;
# run it by hand, see BENCHMARKS.md). The sources must not define main(): benchmark_main does.
find_package(benchmark REQUIRED)
file(GLOB DELTA_BENCH_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(delta_bench ${DELTA_BENCH_SRC})
target_link_libraries(delta_bench PRIVATE benchmark::benchmark benchmark::benchmark_main delta_model
                                          delta_warnings)
# Layers benchmarked by other sources here, when they are part of the build.
foreach(lib delta_sim_mujoco delta_canopen delta_control delta_ident)
  if(TARGET ${lib})
    target_link_libraries(delta_bench PRIVATE ${lib})
  endif()
endforeach()
# bench_eds.cpp reads the simulated drive's data sheet.
target_compile_definitions(delta_bench PRIVATE DELTA_SIM_EDS="${PROJECT_SOURCE_DIR}/config/eds/delta-sim-drive.eds")
