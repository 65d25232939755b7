# delta-ident: identification of the robot's parameters from the node's telemetry
# (excitation trajectory, offline fit). The fit and the excitation are a library of their
# own for the native tests; the program reads the configuration with the node's reader.
find_package(CLI11 REQUIRED)
add_library(delta_ident STATIC excite.cpp fit.cpp svg.cpp)
target_include_directories(delta_ident PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(delta_ident PUBLIC delta_model delta_config PRIVATE delta_warnings)
add_executable(delta-ident main.cpp)
target_link_libraries(delta-ident PRIVATE delta_ident delta_node delta_config CLI11::CLI11 delta_warnings)
install(TARGETS delta-ident RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
