# Model tests: every tests/model/test_*.cpp is its own GoogleTest binary, named
# model_<stem> (test_kinematics.cpp -> model_kinematics), linking delta_model.
file(GLOB DELTA_MODEL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${DELTA_MODEL_TESTS})
  get_filename_component(stem ${src} NAME_WE)
  string(REGEX REPLACE "^test_" "" stem ${stem})
  delta_add_test(model_${stem} SOURCES ${src} LIBS delta_model)
endforeach()

# A small helper that prints model outputs for states read from stdin (full %.17g
# precision); the symbolic derivation in tools/derive is checked against it.
add_executable(model_eval ${CMAKE_CURRENT_SOURCE_DIR}/model_eval.cpp)
target_link_libraries(model_eval PRIVATE delta_model delta_warnings)

# The SymPy derivation (tools/derive) against the C++ model at random states.
# Debian's interpreter, with its python3-sympy and python3-numpy.
add_test(NAME model_sympy_vs_cpp
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/derive/check_cpp.py
                 --eval $<TARGET_FILE:model_eval> --states 400)
set_tests_properties(model_sympy_vs_cpp PROPERTIES LABELS native TIMEOUT 120)
