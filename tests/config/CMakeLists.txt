delta_add_test(test_config_yaml SOURCES test_yaml.cpp LIBS delta_config)
