# Real time: scheduling, memory locking, cycle clocks and statistics, the log hand-off,
# systemd notification, and the allocation / system call guards.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_library(delta_rt STATIC
  alloc_guard.cpp
  clock.cpp
  log.cpp
  notify.cpp
  reporter.cpp
  setup.cpp
  stats.cpp
  syscall_guard.cpp)
target_include_directories(delta_rt PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_rt PUBLIC spdlog::spdlog Threads::Threads PRIVATE PkgConfig::SYSTEMD delta_warnings)
set_target_properties(delta_rt PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The allocation hooks (replacement operator new/delete and malloc family). An object
# library, linked whole: link it into the executables whose allocations are counted
# (the daemon, delta-rtbench, the tests of the cycle).
add_library(delta_rt_alloc_hooks OBJECT alloc_hooks.cpp)
target_include_directories(delta_rt_alloc_hooks PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_compile_options(delta_rt_alloc_hooks PRIVATE -fno-builtin)
target_link_libraries(delta_rt_alloc_hooks PUBLIC delta_rt PRIVATE delta_warnings)

# Unit files and the sysusers.d entry live in systemd/.
add_subdirectory(${PROJECT_SOURCE_DIR}/systemd ${CMAKE_BINARY_DIR}/systemd)
