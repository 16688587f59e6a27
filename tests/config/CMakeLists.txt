# tests for config: being written
