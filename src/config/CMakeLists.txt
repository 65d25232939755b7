# YAML configuration -> typed, validated structs; trajectory CSV files. Load time only.
file(GLOB DELTA_CONFIG_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(delta_config STATIC ${DELTA_CONFIG_SRC})
target_include_directories(delta_config PUBLIC $<BUILD_INTERFACE:${DELTA_INCLUDE_DIR}>)
target_link_libraries(delta_config PUBLIC delta_model yaml-cpp PRIVATE delta_warnings)
set_target_properties(delta_config PROPERTIES POSITION_INDEPENDENT_CODE ON)
