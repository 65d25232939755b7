# The control layer: pose frames and sources, stream monitor, control laws, supervisor
# and the cycle function. Pure: no sockets, no threads, no heap in the cycle.
file(GLOB DELTA_CONTROL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(delta_control STATIC ${DELTA_CONTROL_SRC})
target_include_directories(delta_control PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_control PUBLIC delta_model delta_canopen PRIVATE delta_warnings)
set_target_properties(delta_control PROPERTIES POSITION_INDEPENDENT_CODE ON)
