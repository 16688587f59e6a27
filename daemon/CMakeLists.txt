coverd_library(coverd_daemon
  SOURCES cli.cpp robot_device.cpp drive_tool.cpp bench_tool.cpp metrics_tool.cpp sim_run.cpp sim_tool.cpp
  DEPS coverd_config coverd_khepera coverd_emulator_pty coverd_metrics coverd_planner Boost::program_options)

coverd_program(coverd SOURCES main.cpp DEPS coverd_daemon)
