# delta-model: the robot model on a trajectory file.
find_package(CLI11 REQUIRED)
add_executable(delta-model main.cpp)
target_link_libraries(delta-model PRIVATE delta_config delta_model CLI11::CLI11 delta_warnings)
install(TARGETS delta-model RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
