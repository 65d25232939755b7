# Configuration layer: YAML helper, robot/model sections, trajectory CSV.
delta_add_test(test_config_yaml SOURCES test_yaml.cpp LIBS delta_config)
delta_add_test(test_config_robot SOURCES test_robot.cpp LIBS delta_config)
target_compile_definitions(test_config_robot PRIVATE DELTA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
delta_add_test(test_config_trajectory_csv SOURCES test_trajectory_csv.cpp LIBS delta_config)
