coverd_library(coverd_emulator
  SOURCES geometry.cpp sim_robot.cpp command_processor.cpp
  DEPS coverd_config coverd_khepera)
