# Simulation, for tools and tests only: MuJoCo robot models and simulated CiA 402 drives.
foreach(part mujoco drives)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
