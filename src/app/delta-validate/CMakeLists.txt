# delta-validate: the model against independent MuJoCo multibody models on the report's
# test trajectory (the report's Sec. 4 / Figs. 8-13), tables and CSVs for the plots.
if(TARGET delta_sim_mujoco)
  find_package(CLI11 REQUIRED)
  add_executable(delta-validate main.cpp)
  target_link_libraries(delta-validate PRIVATE delta_sim_mujoco delta_config delta_model CLI11::CLI11
                        delta_warnings)
  install(TARGETS delta-validate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT sim)
endif()
