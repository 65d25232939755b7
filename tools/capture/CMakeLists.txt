# delta-capture: what crossed the bus, from a candump log, checked against the node's
# configuration (tools/capture/capture.hpp). The library is shared with other checkers
# (fault injection scenarios).
if(TARGET delta_node)
  find_package(CLI11 REQUIRED)
  add_library(delta_capture STATIC capture.cpp)
  target_include_directories(delta_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(delta_capture PUBLIC delta_node PRIVATE delta_warnings)
  add_executable(delta-capture main.cpp)
  target_link_libraries(delta-capture PRIVATE delta_capture CLI11::CLI11 delta_warnings)
  install(TARGETS delta-capture RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
