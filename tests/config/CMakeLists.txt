# Configuration layer: YAML helper, robot/model sections, trajectory CSV.
delta_add_test(test_config_yaml SOURCES test_yaml.cpp LIBS delta_config)
delta_add_test(test_config_robot SOURCES test_robot.cpp LIBS delta_config)
target_compile_definitions(test_config_robot PRIVATE DELTA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
delta_add_test(test_config_trajectory_csv SOURCES test_trajectory_csv.cpp LIBS delta_config)
# The estimator lives in the model layer; its test replaces operator new to count
# allocations, so it is a binary of its own.
delta_add_test(test_model_estimator SOURCES test_estimator.cpp LIBS delta_model)
# The replaced operator new/delete pair uses malloc/free deliberately.
target_compile_options(test_model_estimator PRIVATE -Wno-mismatched-new-delete)
# delta-model driven as a program.
delta_add_test(test_delta_model_cli SOURCES test_delta_model_cli.cpp LIBS delta_config)
add_dependencies(test_delta_model_cli delta-model)
target_compile_definitions(test_delta_model_cli PRIVATE DELTA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           DELTA_MODEL_BIN="$<TARGET_FILE:delta-model>")
