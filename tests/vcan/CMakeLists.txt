# Tests on a real kernel CAN bus (vcan), run by tools/vcan/run-suite.sh natively or in a
# QEMU guest; see cmake/DeltaVcan.cmake for delta_add_vcan_test(). Other parts add their
# suites in tests/vcan/<part>.cmake (included below) or tests/vcan/<part>/CMakeLists.txt.
include(${PROJECT_SOURCE_DIR}/cmake/DeltaVcan.cmake)

# The transport itself: separate processes on vcan0 / vcan1 (FD), checked with candump.
add_executable(vcan_cantest cantest.cpp)
target_link_libraries(vcan_cantest PRIVATE delta_io delta_warnings)

set(T ${CMAKE_CURRENT_SOURCE_DIR})
delta_add_vcan_test(NAME io_classic COMMAND ${T}/io_exchange.sh $<TARGET_FILE:vcan_cantest> classic TIMEOUT 120)
delta_add_vcan_test(NAME io_fd COMMAND ${T}/io_exchange.sh $<TARGET_FILE:vcan_cantest> fd TIMEOUT 120)
delta_add_vcan_test(NAME io_filters COMMAND ${T}/io_filters.sh $<TARGET_FILE:vcan_cantest> TIMEOUT 60)
delta_add_vcan_test(NAME io_flood COMMAND ${T}/io_flood.sh $<TARGET_FILE:vcan_cantest> TIMEOUT 60)
delta_add_vcan_test(NAME io_overrun COMMAND ${T}/io_overrun.sh $<TARGET_FILE:vcan_cantest> TIMEOUT 60)
delta_add_vcan_test(NAME io_open_errors COMMAND ${T}/io_open_errors.sh $<TARGET_FILE:vcan_cantest> TIMEOUT 30)

file(GLOB DELTA_VCAN_PARTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part IN LISTS DELTA_VCAN_PARTS)
  include(${part})
endforeach()
file(GLOB DELTA_VCAN_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir IN LISTS DELTA_VCAN_DIRS)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The harness's per-test runner, natively (no CAN needed).
add_test(NAME vcan_harness.run_one COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/harness_selftest.sh
         ${PROJECT_SOURCE_DIR}/tools/vcan/run-one.sh)
set_tests_properties(vcan_harness.run_one PROPERTIES LABELS native TIMEOUT 60)
# The waits bounded in SYNC cycles, natively on a capture file.
add_test(NAME vcan_harness.waits COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/wait_selftest.sh
         ${PROJECT_SOURCE_DIR}/tools/vcan/lib.sh)
set_tests_properties(vcan_harness.waits PROPERTIES LABELS native TIMEOUT 60)
# The progress follower of run-suite.sh leaves nothing holding CTest's output open.
add_test(NAME vcan_harness.follow COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/follow_selftest.sh
         ${PROJECT_SOURCE_DIR}/tools/vcan/follow.sh)
set_tests_properties(vcan_harness.follow PROPERTIES LABELS native TIMEOUT 120)
