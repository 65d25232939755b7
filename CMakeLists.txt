cmake_minimum_required(VERSION 3.25)
project(delta-ct VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

# Warnings are errors in the project's own builds (tools/test.sh, and so CI, turn this on);
# a plain configure leaves it off, so a compiler's false positive cannot stop a user's build.
option(DELTA_WERROR "Treat warnings as errors (tools/test.sh sets it)" OFF)
option(DELTA_BUILD_TESTS "Build the tests" ON)
option(DELTA_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(DELTA_WITH_MUJOCO "Build the MuJoCo validation and plant" ON)

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
if(DELTA_WITH_MUJOCO)
  find_package(mujoco REQUIRED)
endif()

# Common warning flags for every project target.
add_library(delta_warnings INTERFACE)
target_compile_options(delta_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(DELTA_WERROR)
  target_compile_options(delta_warnings INTERFACE -Werror)
endif()
include(cmake/Sanitizers.cmake)

set(DELTA_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include)

# Layers, each using only the layers listed before it.
foreach(layer model config canopen io rt control node sim app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${layer}/CMakeLists.txt)
    add_subdirectory(src/${layer})
  endif()
endforeach()

if(DELTA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/CMakeLists.txt)
  add_subdirectory(tools)
endif()

# The configuration, the packages (cmake/DeltaPackage.cmake).
include(cmake/DeltaPackage.cmake)
