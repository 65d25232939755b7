# MuJoCo models of the delta robot (MJCF generated from the parameters) and their
# exact constrained inverse dynamics: an independent check of the model.
if(DELTA_WITH_MUJOCO)
  file(GLOB DELTA_SIM_MUJOCO_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  add_library(delta_sim_mujoco STATIC ${DELTA_SIM_MUJOCO_SRC})
  target_include_directories(delta_sim_mujoco PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
  target_link_libraries(delta_sim_mujoco PUBLIC delta_model mujoco::mujoco PRIVATE delta_warnings)
  set_target_properties(delta_sim_mujoco PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()
