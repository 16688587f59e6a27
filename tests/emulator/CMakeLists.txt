# tests for emulator: being written
