coverd_test(test_driver
  SOURCES driver_memory_test.cpp odometry_test.cpp serial_link_test.cpp
  DEPS coverd_khepera coverd_emulator_pty)
target_include_directories(test_driver PRIVATE ${PROJECT_SOURCE_DIR}/tests)

coverd_test(test_link_emulator
  SOURCES link_emulator_test.cpp
  DEPS coverd_khepera coverd_emulator_pty coverd_config)
target_include_directories(test_link_emulator PRIVATE ${PROJECT_SOURCE_DIR}/tests)
