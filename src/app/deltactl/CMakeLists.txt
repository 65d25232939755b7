# deltactl: status client of deltactd's unix socket.
find_package(CLI11 REQUIRED)
add_executable(deltactl main.cpp)
target_link_libraries(deltactl PRIVATE CLI11::CLI11 delta_warnings)
install(TARGETS deltactl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
