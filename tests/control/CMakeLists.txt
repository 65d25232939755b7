# Control layer tests: every test_*.cpp is its own GoogleTest binary control_<stem>.
file(GLOB DELTA_CONTROL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${DELTA_CONTROL_TESTS})
  get_filename_component(stem ${src} NAME_WE)
  string(REGEX REPLACE "^test_" "" stem ${stem})
  delta_add_test(control_${stem} SOURCES ${src} LIBS delta_control)
endforeach()
# The DBC file the frame test parses.
target_compile_definitions(control_pose_frames PRIVATE
  DELTA_POSE_DBC="${PROJECT_SOURCE_DIR}/config/pose_frames.dbc")
# This binary replaces the global operator new/delete with malloc/free to count
# allocations; GCC's -Wmismatched-new-delete flags the (correct) free() in them.
target_compile_options(control_step_alloc PRIVATE -Wno-mismatched-new-delete)
