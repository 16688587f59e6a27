coverd_test(test_config SINGLE_THREADED
  SOURCES test_json_reader.cpp test_world.cpp test_random_world.cpp test_config.cpp test_input_corpus.cpp test_files.cpp
          ${PROJECT_SOURCE_DIR}/tests/fuzz/config_fuzz_body.cpp
          ${PROJECT_SOURCE_DIR}/tests/fuzz/world_fuzz_body.cpp
  DEPS coverd_config)
# The fuzz bodies and the corpus replay helper live with the fuzz targets.
target_include_directories(test_config PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz ${PROJECT_SOURCE_DIR}/tests)
