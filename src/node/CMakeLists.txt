# The controller node: configuration of the whole daemon, the cycle that wires the
# CANopen master, the controller and a transport, telemetry and the status socket.
file(GLOB DELTA_NODE_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(delta_node STATIC ${DELTA_NODE_SRC})
target_include_directories(delta_node PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_node PUBLIC delta_control delta_canopen delta_io delta_rt delta_config spdlog::spdlog
                      PRIVATE delta_warnings)
set_target_properties(delta_node PROPERTIES POSITION_INDEPENDENT_CODE ON)
