# Pure math: parameters, kinematics, dynamics, trajectories. No I/O, no heap in the cycle.
file(GLOB DELTA_MODEL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(delta_model STATIC ${DELTA_MODEL_SRC})
target_include_directories(delta_model PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_model PUBLIC Eigen3::Eigen PRIVATE delta_warnings)
set_target_properties(delta_model PROPERTIES POSITION_INDEPENDENT_CODE ON)
