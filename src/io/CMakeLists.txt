# Transports: SocketCAN (classic and FD, filters, error frames, timestamps) and an
# in-process loopback bus for tests. Thin; uses only the canopen frame type.
file(GLOB DELTA_IO_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(delta_io STATIC ${DELTA_IO_SRC})
target_include_directories(delta_io PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_io PUBLIC delta_canopen Threads::Threads PRIVATE delta_warnings)
set_target_properties(delta_io PROPERTIES POSITION_INDEPENDENT_CODE ON)
