find_package(GTest REQUIRED)
include(GoogleTest)

# delta_add_test(NAME SOURCES... LIBS ...): a GoogleTest binary registered with CTest.
function(delta_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main delta_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS native)
endfunction()

foreach(part model config canopen io rt control node daemon mujoco sim replay closedloop ident vcan vcan_can vcan_faults vcan_systemd bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
