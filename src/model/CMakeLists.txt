add_library(delta_model STATIC params.cpp kinematics.cpp dynamics.cpp)
target_include_directories(delta_model PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_model PUBLIC Eigen3::Eigen PRIVATE delta_warnings)
set_target_properties(delta_model PROPERTIES POSITION_INDEPENDENT_CODE ON)
