# Pure CANopen protocol: frames in, frames out. No sockets.
file(GLOB DELTA_CANOPEN_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(delta_canopen STATIC ${DELTA_CANOPEN_SRC})
target_include_directories(delta_canopen PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_canopen PRIVATE delta_warnings)
set_target_properties(delta_canopen PROPERTIES POSITION_INDEPENDENT_CODE ON)
