coverd_test(test_config
  SOURCES test_json_reader.cpp test_world.cpp test_config.cpp
  DEPS coverd_config)
