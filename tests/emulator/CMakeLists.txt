coverd_test(test_emulator SINGLE_THREADED
  SOURCES test_geometry.cpp test_motion.cpp test_collision.cpp test_ir.cpp
          test_command_processor.cpp test_truth.cpp test_faults.cpp
  DEPS coverd_emulator coverd_emulator_pty)
