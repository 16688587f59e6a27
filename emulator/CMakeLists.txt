coverd_library(coverd_emulator
  SOURCES geometry.cpp ir_model.cpp sim_robot.cpp command_processor.cpp truth.cpp
  DEPS coverd_config coverd_khepera coverd_metrics)

# The emulator on a pseudo-terminal: line framing, clocks, line timing, faults, traces.
coverd_library(coverd_emulator_pty
  SOURCES faults.cpp pty.cpp server.cpp trace.cpp emulator_thread.cpp
  DEPS coverd_emulator Boost::headers Threads::Threads)

coverd_program(khepera-emu SOURCES emu_main.cpp DEPS coverd_emulator_pty Boost::program_options)
